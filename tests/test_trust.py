"""The trust model (docs/architecture.md, "Trust"): no call sequence crashes the
interpreter, bad input is refused before anything changes, nothing a user loads runs
code. Cases that crashed the interpreter before run in subprocesses and assert the
exit status."""
import copy
import json
import os
import pickle
import subprocess
import sys
import textwrap

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _python(code: str, timeout: int = 300, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env=dict(os.environ, PYTHONPATH=ROOT, **(env or {})))


# ------------------------------------------------------------ memory safety of the batch
BATCH_CASES = {
    "sub-env reset": "envs.unwrapped.envs[1].reset(seed=5)",
    "sub-env set_state": "envs.unwrapped.envs[1].set_state(envs.unwrapped.envs[2].get_state())",
    "sub-env step": "envs.unwrapped.envs[1].step(a[1])",
    "sub-env close": "envs.unwrapped.envs[1].close()",
    "call close": "envs.call('close')",
    "call set_state raising": """
        s = envs.unwrapped.envs[0].get_state(); s['elapsed_steps'] = 10 ** 30
        try:
            envs.call('set_state', s)
        except ValueError:
            pass""",
    "deepcopy then close the original": "c = copy.deepcopy(envs); envs.close(); envs = c",
    "pickle then close the original": "c = pickle.loads(pickle.dumps(envs)); envs.close(); envs = c",
}


@pytest.mark.parametrize("case", sorted(BATCH_CASES))
def test_no_call_sequence_leaves_the_batch_a_dropped_scene(case):
    """Each sequence used to step freed or foreign Chipmunk memory (SIGSEGV); now the batch
    reloads the changed robot, or refuses with a clear error."""
    code = f"""
        import copy, pickle, gymnasium as gym, numpy as np, lm_envs
        envs = gym.make_vec("LMRobot-R1-v0", 4)
        envs.reset(seed=0)
        a = np.zeros(envs.action_space.shape, np.float32)
        envs.step(a)
{textwrap.indent(textwrap.dedent(BATCH_CASES[case]), ' ' * 8)}
        try:
            for _ in range(5):
                envs.step(a)
            print("stepped")
        except RuntimeError as e:
            print("refused", e)
    """
    out = _python(code)
    assert out.returncode == 0, (out.returncode, out.stderr[-2000:])
    want = "refused" if "close" in case and "copy" not in case and "pickle" not in case else "stepped"
    assert out.stdout.strip().startswith(want), out.stdout


def test_a_closed_batch_refuses_every_call():
    envs = gym.make_vec("LMRobot-R1-v0", 2)
    envs.reset(seed=0)
    envs.close()
    a = np.zeros(envs.action_space.shape, np.float32)
    for call in (lambda: envs.step(a), lambda: envs.reset(seed=0), lambda: envs.call("get_state"),
                 lambda: envs.get_attr("goal_range"), lambda: copy.deepcopy(envs)):
        with pytest.raises(gym.error.ClosedEnvironmentError, match="closed"):
            call()
    envs.close()                        # a second close is a no-op


def test_call_is_all_or_none():
    """A call that fails in the last env leaves the ones before it as they were, and the
    batch continues as if the call had not been made."""
    envs = gym.make_vec("LMRobot-R2-v0", 3)
    envs.reset(seed=0)
    a = np.random.default_rng(0).uniform(-1, 1, envs.action_space.shape).astype(np.float32)
    envs.step(a)
    before = envs.call("get_state")
    envs.unwrapped.envs[2].start_range = 1.0e3        # env 2 refuses a goal range the others take
    with pytest.raises(ValueError, match="start_range"):
        envs.call("set_goal_range", (0.05, 1.0))
    assert envs.get_attr("goal_range") == ((0.05, 2.0),) * 3
    assert envs.call("get_state") == before
    envs.unwrapped.envs[2].start_range = 1.0
    ref = gym.make_vec("LMRobot-R2-v0", 3)
    ref.reset(seed=0)
    ref.step(a)
    assert np.array_equal(envs.step(a)[0], ref.step(a)[0])


@pytest.mark.parametrize("dump,load", [(pickle.dumps, pickle.loads), (cloudpickle.dumps, cloudpickle.loads),
                                       (copy.deepcopy, None)], ids=["pickle", "cloudpickle", "deepcopy"])
@pytest.mark.parametrize("env_id,control", [("LMRobot-R3-v0", "mode"), ("LMRobot-R1-Obstacles-v0", "torque")])
def test_batches_copy_with_their_own_scenes_and_continue_bit_for_bit(dump, load, env_id, control):
    envs = gym.make_vec(env_id, 3, control=control, max_episode_steps=30)
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 1, (40,) + envs.action_space.shape).astype(np.float32)
    envs.reset(seed=4)
    for a in acts[:7]:
        envs.step(a)
    c = dump(envs) if load is None else load(dump(envs))
    mine = [envs.step(a) for a in acts[7:]]
    envs.close()                     # the copy owns its scenes: closing the original cannot touch it
    theirs = [c.step(a) for a in acts[7:]]
    for x, y in zip(mine, theirs):
        assert np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1])
        assert np.array_equal(x[2], y[2]) and np.array_equal(x[3], y[3])


def test_an_unpickled_batch_steps_in_another_process(tmp_path):
    envs = gym.make_vec("LMRobot-R3-v0", 2)
    envs.reset(seed=0)
    envs.step(np.zeros(envs.action_space.shape, np.float32))
    (tmp_path / "b.pkl").write_bytes(pickle.dumps(envs))
    out = _python(f"""
        import pickle, numpy as np, lm_envs
        envs = pickle.loads(open({str(tmp_path / 'b.pkl')!r}, "rb").read())
        for _ in range(3):
            envs.step(np.zeros(envs.action_space.shape, np.float32))
        print("ok")
    """)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


# ------------------------------------------------------------------ truncation
def test_truncation_counts_steps_since_reset_in_the_single_env_and_the_batch():
    """set_state restores elapsed_steps but not the time limit's count (Gymnasium's
    TimeLimit semantics), in gym.make and gym.make_vec alike."""
    single = gym.make("LMRobot-R1-v0", max_episode_steps=10)
    batch = gym.make_vec("LMRobot-R1-v0", 1, max_episode_steps=10)
    single.reset(seed=0)
    batch.reset(seed=0)
    a = np.zeros(single.action_space.shape, np.float32)
    for _ in range(3):
        single.step(a)
        batch.step(a[None])
    st = single.unwrapped.get_state()
    st["elapsed_steps"] = 9
    st.pop("physics")
    single.unwrapped.set_state(st)
    batch.call("set_state", st)
    assert batch.call("get_state")[0]["elapsed_steps"] == single.unwrapped.get_state()["elapsed_steps"] == 9
    flags = [(single.step(a)[3], bool(batch.step(a[None])[3][0])) for _ in range(7)]
    assert flags == [(False, False)] * 6 + [(True, True)]


# ---------------------------------------------------------- set_state refuses bad states
def _state(env_id: str = "LMRobot-R3-Obstacles-v0", control: str = "torque", steps: int = 20):
    env = gym.make(env_id, control=control).unwrapped
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(steps):
        env.step(env.action_space.sample())
    return env, env.get_state()


def _edit(state: dict, path: tuple, value) -> dict:
    st = copy.deepcopy(state)
    node = st
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return st


def _bad_physics(st: dict) -> dict:
    ph = st["physics"]
    arb = ph["arbiters"][0] if ph["arbiters"] else ["foot", "surface", 0, 1, []]
    return {
        "pivot impulse of one number": _edit(st, ("physics", "impulses", "shoulder"), (0.0,)),
        "motor impulse of none": _edit(st, ("physics", "impulses", "motor1"), ()),
        "unknown constraint": _edit(st, ("physics", "impulses", "spring"), (0.0,)),
        "impulse array": _edit(st, ("physics", "impulses", "elbow"), np.zeros(5)),
        "huge impulse": _edit(st, ("physics", "impulses", "elbow"), (1e300, 0.0)),
        "motor as a brake": _edit(st, ("physics", "brakes"), {**ph["brakes"], "motor1": (True, (0.0, 0.0))}),
        "class as a brake": _edit(st, ("physics", "brakes"), {"__class__": (True, (0.0, 0.0))}),
        "brake engaged 'no'": _edit(st, ("physics", "brakes", "base_brake"), ("no", ph["brakes"]["base_brake"][1])),
        "zero dt": _edit(st, ("physics", "dt"), 0.5),
        "negative dt": _edit(st, ("physics", "dt"), -1 / 240),
        "huge dt": _edit(st, ("physics", "dt"), 1e300),
        "unknown shapes": _edit(st, ("physics", "arbiters"), [["foot", "moon", 0, 1, []]]),
        "negative age": _edit(st, ("physics", "arbiters"), [["foot", "surface", -1, 1, []]]),
        "huge age": _edit(st, ("physics", "arbiters"), [["foot", "surface", 10 ** 9, 1, []]]),
        "string age": _edit(st, ("physics", "arbiters"), [["foot", "surface", "0", 1, []]]),
        "duplicate pairs": _edit(st, ("physics", "arbiters"), [arb, arb]),
        "100k fake pairs": _edit(st, ("physics", "arbiters"), [["foot", "surface", 0, 1, []]] * 100_000),
        "platform y = 5": _edit(st, ("physics", "bodies", "platform"), (st["alpha"], 5.0) +
                                tuple(ph["bodies"]["platform"][2:])),
        "huge velocity": _edit(st, ("physics", "bodies", "link1"), tuple(ph["bodies"]["link1"][:3]) + (1e300,) +
                               tuple(ph["bodies"]["link1"][4:])),
        "other mu": _edit(st, ("physics", "params", "mu"), 0.1),
        "other physics_hz": _edit(_edit(st, ("physics", "params", "physics_hz"), 480), ("physics", "dt"), 1 / 480),
        "FREE with a contact phase": {**st, "mode": "FREE", "phase": "CONTACT"},
        "mode inf": {**st, "mode": float("inf")},
        "mode 1.5": {**st, "mode": 1.5},
        "elapsed_steps 10**30": {**st, "elapsed_steps": 10 ** 30},
        "circles dropped": {k: v for k, v in st.items() if k != "obstacles"},
        "named velocity 1e300": {k: v for k, v in {**st, "xi_dot": 1e300}.items() if k != "physics"},
    }


def test_every_bad_state_is_refused_before_anything_changes():
    env, st = _state()
    other = gym.make("LMRobot-R3-Obstacles-v0", control="torque").unwrapped
    other.reset(seed=9)
    before, scene = other.get_state(), other._scene
    cases = _bad_physics(st)
    for name, bad in cases.items():
        with pytest.raises((ValueError, TypeError)) as err:
            other.set_state(bad)
        assert "state" in str(err.value) or "params" in str(err.value), (name, err.value)
        assert other._scene is scene and other.get_state() == before, name
    other.set_state(st)                 # the good state still loads, after all the refusals
    assert other.get_state() == st


def test_a_state_with_circles_is_refused_by_an_env_without_them():
    _, st = _state("LMRobot-R1-Obstacles-v0", "mode")
    plain = gym.make("LMRobot-R1-v0").unwrapped
    plain.reset(seed=0)
    with pytest.raises(ValueError, match="obstacle"):
        plain.set_state(st)


def test_brake_names_cannot_reach_other_attributes():
    """restore used to getattr() any brake key: a motor became a 50 N m brake, and
    '__class__' wrote onto the Scene class for every scene of the process."""
    from lm_envs.physics import Scene

    env, st = _state("LMRobot-R3-v0", "mode")
    for key in ("motor1", "__class__"):
        with pytest.raises(ValueError, match="brakes"):
            env.set_state(_edit(st, ("physics", "brakes"), {key: (True, (0.0, 0.0))}))
    assert not hasattr(Scene, "d") and env._scene.motor1.max_force <= env.params.tau_max


# -------------------------------------------------------- exact restore on every id
@pytest.mark.parametrize("env_id", ["LMRobot-R1-Obstacles-v0", "LMRobot-R2-Obstacles-v0", "LMRobot-R3-Obstacles-v0"])
@pytest.mark.parametrize("control", ["mode", "torque"])
def test_restore_is_exact_on_the_obstacle_ids_through_circle_contacts(env_id, control):
    """With circles, two contact pairs can touch in one substep; Chipmunk solves them in
    its broad phase's order. Obstacle scenes use a spatial hash (a function of the
    shapes' positions, physics.BROAD_PHASE_CELL) instead of the bounding-box tree (a
    function of its history), so a restored scene continues bit for bit also through
    windows with a circle contact: at 44b8a54 0-6 of 80 restore points diverged."""
    env = gym.make(env_id, control=control).unwrapped
    other = gym.make(env_id, control=control).unwrapped
    k, windows, touching = 8, 0, 0
    for ep in range(3):
        rng = np.random.default_rng(ep)
        env.reset(seed=ep)
        acts = rng.uniform(-1, 1, (120 + k,) + env.action_space.shape)
        states, obs, touched = {}, [], []
        for t in range(120 + k):
            if t % 8 == 0 and t < 120:
                states[t] = json.loads(json.dumps(env.get_state()))
            o, _, _, _, info = env.step(acts[t])
            obs.append(o)
            touched.append(bool(info["collision"]))
        for t, st in states.items():
            other.set_state(st)
            for j in range(k):
                assert np.array_equal(other.step(acts[t + j])[0], obs[t + j]), (ep, t, j)
            windows += 1
            touching += any(touched[t:t + k])
    assert windows == 45 and touching >= 1       # some windows hold a circle contact


# --------------------------------------------------------------- the rest of the door
@pytest.mark.parametrize("options,match", [
    ([1, 2], "options must be a dict"), ({"goal": {"xi": "0.3"}}, "finite number"),
    ({"goal": {"xi": True}}, "finite number"), ({"obstacles": [(1e39, 0.5, 0.1)]}, "beyond"),
    ({"obstacles": [(True, 0.5, 0.1)]}, "numbers"),
])
def test_bad_reset_options_raise(options, match):
    env = gym.make("LMRobot-R1-Obstacles-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options=options)


def test_bad_seeds_and_layouts_raise():
    with pytest.raises(ValueError, match="pair"):
        gym.make("LMRobot-R1-v0", obstacles={"count": 0})
    for seed in (1.5, -1, True, "3"):
        with pytest.raises(ValueError, match="seed"):
            gym.make("LMRobot-R1-v0").reset(seed=seed)
    envs = gym.make_vec("LMRobot-R1-v0", 2)
    for seed in (1.5, [0, -1], [0]):
        with pytest.raises(ValueError, match="seed"):
            envs.reset(seed=seed)


def test_oracles_refuse_observations_of_another_layout_and_nan():
    from baselines import make_oracle

    plain, obst = gym.make("LMRobot-R1-v0"), gym.make("LMRobot-R1-Obstacles-v0")
    o_plain, o_obst = plain.reset(seed=0)[0], obst.reset(seed=0)[0]
    with pytest.raises(ValueError, match="with obstacle slots"):
        make_oracle("LMRobot-R1-v0").predict(o_obst)
    with pytest.raises(ValueError, match="without obstacle slots"):
        make_oracle("LMRobot-R1-Obstacles-v0", "geometric").predict(o_plain)
    with pytest.raises(ValueError, match="NaN"):
        make_oracle(plain).predict(np.full_like(o_plain, np.nan))
    make_oracle(obst, "stroke").predict(o_obst)          # an oracle made for the env takes its observations


# ----------------------------------------------------------------- numba without cache
def test_the_batch_compiles_without_a_writable_cache(tmp_path):
    """A read-only install and home: numba has no cache locator. The batch compiles
    without the cache (one warning), says it compiles cold, and runs."""
    import shutil
    pkg = tmp_path / "pkg"
    shutil.copytree(os.path.join(ROOT, "lm_envs"), pkg / "lm_envs", ignore=shutil.ignore_patterns("__pycache__"))
    (pkg / "lm_envs" / "__pycache__").write_text("")   # no directory can be made there
    out = subprocess.run([sys.executable, "-W", "always", "-c", textwrap.dedent("""
        import gymnasium as gym, lm_envs, numpy as np
        assert lm_envs.__file__.startswith(%r)
        envs = gym.make_vec("LMRobot-R1-v0", 2)
        envs.reset(seed=0)
        envs.step(np.zeros(envs.action_space.shape, np.float32))
        print("ok")
    """ % str(pkg))], capture_output=True, text=True, timeout=300, cwd=str(tmp_path),
        env=dict(os.environ, PYTHONPATH=str(pkg), NUMBA_CACHE_DIR="/dev/null/numba",
                 XDG_CACHE_HOME="/dev/null/cache", HOME="/dev/null"))
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-3000:]
    assert "no writable cache" in out.stderr and "compiling the controller" in out.stderr


# ---------------------------------------------------------------- fuzzing call sequences
def _fuzz(env_id: str, cases: int, seed: int) -> None:
    out = subprocess.run([sys.executable, os.path.join(ROOT, "tests", "fuzz_calls.py"), "--env", env_id,
                          "--cases", str(cases), "--seed", str(seed)], capture_output=True, text=True,
                         timeout=3600, cwd=ROOT, env=dict(os.environ, PYTHONPATH=ROOT))
    assert out.returncode == 0, (out.returncode, out.stderr[-3000:])
    assert "no crash" in out.stdout


@pytest.mark.parametrize("env_id", ["LMRobot-R2-v0", "LMRobot-R3-Obstacles-v0"])
def test_fuzzed_call_sequences_never_crash(env_id):
    """A 200-case slice (100 per id) of the seeded fuzzer (tests/fuzz_calls.py)."""
    _fuzz(env_id, 100, 0)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS + lm_envs.OBSTACLE_ENV_IDS))
def test_fuzzed_call_sequences_never_crash_2000_cases(env_id):
    _fuzz(env_id, 2000, 10_000)


# ---------------------------------------------------------------- nothing loaded runs code
class _Payload:
    """Unpickling this creates the file ``path``."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def _shipped_copy(tmp_path, name="agent"):
    import shutil

    import agents.pretrained
    dst = tmp_path / name
    shutil.copytree(agents.pretrained.path("LMRobot-R3-v0"), dst)
    return dst


def test_pickled_payloads_in_saved_agents_and_runs_never_run(tmp_path):
    torch = pytest.importorskip("torch")
    from agents.policies import load_policy

    pwned = tmp_path / "PWNED"
    legacy = _shipped_copy(tmp_path, "legacy")              # format 1: policy.zip
    (legacy / "policy.safetensors").unlink()
    torch.save({"state_dict": _Payload(pwned)}, legacy / "policy.zip")
    run = _shipped_copy(tmp_path, "run")                    # a run of an older version: model.zip + vecnormalize.pkl
    (run / "policy.safetensors").unlink()
    (run / "model.zip").write_bytes(b"PK")
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(_Payload(pwned)))
    for path in (legacy, run):
        with pytest.raises(ValueError, match="trusted=True"):
            load_policy(str(path))
    assert not pwned.exists()
    with pytest.warns(UserWarning, match="unpickling"), pytest.raises(Exception):
        load_policy(str(legacy), trusted=True)              # the explicit opt-in does unpickle (and warns)
    assert pwned.exists()


def test_an_agent_json_naming_other_callables_runs_nothing(tmp_path):
    from agents.policies import load_policy, make_agent_env

    pwned = tmp_path / "PWNED"
    agent = _shipped_copy(tmp_path)
    meta = json.loads((agent / "agent.json").read_text())
    meta["env_wrapper"] = [{"builtins.vars": {}}, {"builtins.dict": {f"~;touch {pwned};#": 1}}, {"builtins.max": {}},
                           {"os.system": {}}]
    (agent / "agent.json").write_text(json.dumps(meta))
    for load in (load_policy, lambda p: make_agent_env("LMRobot-R3-v0", p)):
        with pytest.raises(ValueError, match="not one of this project's classes"):
            load(str(agent))
    assert not pwned.exists()


def test_policy_kwargs_of_a_conf_file_are_read_as_data(tmp_path):
    from agents.config import load_hyperparams

    pwned = tmp_path / "PWNED"
    conf = tmp_path / "ppo.yml"
    conf.write_text(f"LMRobot-R1-v0:\n  policy_kwargs: \"__import__('os').system('touch {pwned}')\"\n")
    with pytest.raises(ValueError, match="not allowed"):
        load_hyperparams("LMRobot-R1-v0", str(conf))
    assert not pwned.exists()


def _meta_case(agent, edit):
    meta = json.loads((agent / "agent.json").read_text())
    edit(meta)
    (agent / "agent.json").write_text(json.dumps(meta))


@pytest.mark.parametrize("case,match", [
    ("another env", "the policy takes observations"), ("truncated", "not valid JSON"),
    ("a list", "JSON object"), ("format_version '2'", "format_version"), ("format x", "format"),
    ("algo dqn", "algo"), ("no obs_rms", "obs_rms"), ("obs_rms of another shape", "obs_rms"),
    ("unknown env", "not an lm_envs id"), ("bad tensor", "tensor"), ("obs_clip -1", "obs_clip"),
])
def test_bad_saved_agents_are_refused_at_load_with_the_path(tmp_path, case, match):
    pytest.importorskip("torch")
    from agents.policies import load_policy

    agent = _shipped_copy(tmp_path)
    if case == "another env":
        _meta_case(agent, lambda m: m.update(env="LMRobot-R1-v0"))
    elif case == "truncated":
        (agent / "agent.json").write_text((agent / "agent.json").read_text()[:40])
    elif case == "a list":
        (agent / "agent.json").write_text("[1, 2]")
    elif case == "format_version '2'":
        _meta_case(agent, lambda m: m.update(format_version="2"))
    elif case == "format x":
        _meta_case(agent, lambda m: m.update(format="x"))
    elif case == "algo dqn":
        _meta_case(agent, lambda m: m.update(algo="dqn"))
    elif case == "no obs_rms":
        (agent / "obs_rms.npz").unlink()
    elif case == "obs_rms of another shape":
        np.savez(agent / "obs_rms.npz", mean=np.zeros(3), var=np.ones(3), count=1.0)
    elif case == "unknown env":
        _meta_case(agent, lambda m: m.update(env="CartPole-v1"))
    elif case == "obs_clip -1":
        _meta_case(agent, lambda m: m.update(obs_clip=-1))
    elif case == "bad tensor":
        from safetensors.torch import load_file, save_file
        w = load_file(agent / "policy.safetensors")
        w["log_std"] = w["log_std"][:1].clone()
        save_file(w, agent / "policy.safetensors")
    with pytest.raises(ValueError, match=match) as err:
        load_policy(str(agent))
    assert str(agent) in str(err.value)


# ------------------------------------------------------------------- sweeps and Ray
SMOKE = """name: t
envs: [{id: LMRobot-R1-v0}]
algorithms: [{name: ppo, trainer: ppo, controls: [mode], timesteps: 2048}]
seeds: [0]
evaluation: {oracles: [stroke], tasks: 2}
"""


@pytest.mark.parametrize("edit,match", [
    (("evaluation: {oracles: [stroke], tasks: 2}", "evaluation: {oracles: [strok], tasks: 2}"), "oracles"),
    (("seeds: [0]", "seeds: [0, 0]"), "repeat a seed"),
    (("seeds: [0]", "seeds: [0]\nresources: {cpus: 2}"), "unknown key"),
    (("seeds: [0]", "seeds: [0]\nresources: {cpu: -1}"), "resources cpu"),
    (("seeds: [0]", "seeds: [0]\nsearch: {optuna: {num_sample: 3}}"), "unknown key"),
    (("timesteps: 2048", "timesteps: true"), "timesteps"),
    (("timesteps: 2048", "timesteps: 2048, hyperparams: {learning_rate: -0.1}"), "learning_rate"),
    (("seeds: [0]", "seeds: [0]\nsearch: {grid: {learning_rate: 0.001}}"), "non-empty list"),
    (("controls: [mode]", "controls: [torq]"), "controls"),
    (("id: LMRobot-R1-v0", "id: LMRobot-R9-v0"), "not registered"),
])
def test_a_sweep_file_is_validated_before_any_trial(tmp_path, edit, match):
    pytest.importorskip("yaml")
    from agents.sweep import load_sweep

    f = tmp_path / "s.yml"
    assert edit[0] in SMOKE
    f.write_text(SMOKE.replace(edit[0], edit[1]))
    with pytest.raises(ValueError, match=match):
        load_sweep(str(f))
    f.write_text(SMOKE)
    assert load_sweep(str(f)).name == "t"


def test_a_local_sweeps_ray_refuses_clients_without_its_token():
    pytest.importorskip("ray")
    code = """
        import os, subprocess, sys
        os.environ.pop("RAY_AUTH_MODE", None); os.environ.pop("RAY_AUTH_TOKEN", None)
        import ray
        from agents.sweep import init_local_ray
        init_local_ray(num_cpus=1)
        gcs = ray.get_runtime_context().gcs_address
        probe = "import ray; ray.init(address=%r, log_to_driver=False); print('CONNECTED')" % gcs
        env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_AUTH")}
        r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, env=env)
        print("stranger", r.returncode, "CONNECTED" in r.stdout, "AuthenticationError" in r.stderr)
        r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
        print("owner", r.returncode, "CONNECTED" in r.stdout)
        ray.shutdown()
    """
    out = _python(code, timeout=400)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "stranger 1 False True" in out.stdout and "owner 0 True" in out.stdout, out.stdout
