"""The compiled step against the Python controller, and the native batched env
(gym.make_vec, lm_envs.vector) against N single envs."""
import math
import types

import gymnasium as gym
import numpy as np
import pytest
from lm_envs.compat import GYMNASIUM_AUTORESET_MODES, AutoresetMode

import lm_envs
from baselines import make_oracle
from lm_envs.vector import LMRobotVectorEnv


def _equal(a, b) -> bool:
    if isinstance(b, tuple):
        return isinstance(a, tuple) and len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(b, dict):
        return set(a) == set(b) and all(_equal(a[k], b[k]) for k in b)
    if isinstance(b, np.ndarray) and b.dtype == object:
        return a.dtype == object and len(a) == len(b) and all(
            (y is None and x is None) or (y is not None and _equal(x, y)) for x, y in zip(a, b))
    if isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


def _pair(env_id, n, mode, threads=1, **kw):
    vec = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", autoreset_mode=mode, threads=threads, **kw)
    if GYMNASIUM_AUTORESET_MODES:
        ref = gym.make_vec(env_id, n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kw)
    elif mode == AutoresetMode.NEXT_STEP:        # Gymnasium 1.0: next-step autoreset only
        ref = gym.make_vec(env_id, n, vectorization_mode="sync", **kw)
    else:
        pytest.skip("Gymnasium 1.0's SyncVectorEnv has no same-step autoreset to compare with")
    return vec, ref


def _run_both(vec, ref, steps, seed=3, actions=None):
    """Step both with the same actions; assert every output equal, bit for bit."""
    rng = np.random.default_rng(seed)
    assert _equal(vec.reset(seed=seed), ref.reset(seed=seed))
    dones = 0
    for t in range(steps):
        a = actions(t) if actions else rng.uniform(-1, 1, size=vec.action_space.shape).astype(np.float32)
        out, want = vec.step(a), ref.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), out, want):
            assert _equal(x, y), f"step {t}: {name} differs"
        dones += int(np.sum(out[2] | out[3]))
    return dones


def _python_step_env(k, scene, ctl, a, prev_distance):
    """KernelRows.step_env with the substeps in lm_envs.controller (the compiled
    step's reference); the command and the task numbers from the same rows."""
    from lm_envs import _kernel as K
    from lm_envs import _rows
    from lm_envs import _task_rows as TR

    if scene is not k.scene:
        k.H[0], k.scene = _rows.handles_row(scene), scene
    TR.encode_command(np.asarray(a, dtype=np.float64), k.mode_control, k.mode_index, k.P[K.P_UMAX], k.P[K.P_TAU],
               k.own_brakes, k.cmd[0])
    st = ctl.step_command(tuple(float(v) for v in k.cmd[0]), k.mode_control)
    k.S[0] = 0.0
    k.S[0, [K.S_SLIP, K.S_CSUB, K.S_SAT, K.S_FOLD, K.S_EDGE, K.S_EFFORT]] = (
        st.slip, st.contact_substeps, st.saturation, st.fold_guard, st.edge_guard, st.effort)
    k.S[0, [K.S_T1, K.S_T2, K.S_PK1, K.S_PK2]] = (*st.torque, *st.torque_peak)
    _rows.read_controller(ctl, k.C[0])
    K.read_state(k.H[0], k.P, k.X[0])
    k.prev[0] = prev_distance
    TR.task_rows(k.C, k.X, k.S, k.goal, k.prev, k.sliders, k.speeds, k.mode_index, k.T, k.mode_control, k.released,
                 k.flat, k.obs, k.ag, k.dg, k.I, k.ok, k.active)


@pytest.mark.parametrize("env_id,kwargs", [(e, {"control": c}) for e in lm_envs.ENV_IDS for c in ("mode", "torque")]
                         + [("LMRobot-R3-Obstacles-v0", {}), ("LMRobot-R2-Obstacles-v0", {"obs_format": "goal"})])
def test_the_compiled_step_is_the_python_controller_bit_for_bit(env_id, kwargs):
    """env.step runs the compiled controller (lm_envs._kernel); the same env stepped by
    lm_envs.controller gives the same obs, reward, flags, info and state, bit for bit,
    through episodes that end and reset."""
    env = gym.make(env_id, max_episode_steps=40, **kwargs)
    ref = gym.make(env_id, max_episode_steps=40, **kwargs)
    rng = np.random.default_rng(11)
    assert _equal(env.reset(seed=4), ref.reset(seed=4))
    k = ref.unwrapped._krows
    k.step_env = types.MethodType(_python_step_env, k)
    for t in range(120):
        a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        out, want = env.step(a), ref.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated", "info"), out, want):
            assert _equal(x, y), f"step {t}: {name} differs"
        assert _equal(env.unwrapped.get_state(), ref.unwrapped.get_state()), f"step {t}: state differs"
        if out[2] or out[3]:
            assert _equal(env.reset(), ref.reset())


@pytest.mark.parametrize("control", ["mode", "torque"])
def test_batch_is_bit_identical_to_single_envs_across_resets(env_id, control):
    """Each robot of the batch follows the single env with the same seed and actions,
    through truncations and NEXT_STEP autoresets (obs, rewards, flags, every info key)."""
    vec, ref = _pair(env_id, 3, AutoresetMode.NEXT_STEP, control=control, max_episode_steps=25)
    assert _run_both(vec, ref, 80) >= 9


def test_two_threads_give_the_same_episodes():
    """threads=2 steps two halves of the batch at once (the kernel runs without the GIL;
    obstacle contacts fire Pymunk's Python callbacks from both threads)."""
    vec, ref = _pair("LMRobot-R3-Obstacles-v0", 5, AutoresetMode.NEXT_STEP, max_episode_steps=20, threads=2)
    assert vec.unwrapped.threads == 2
    assert _run_both(vec, ref, 45) >= 10


@pytest.mark.parametrize("env_id,kwargs", [("LMRobot-R3-Obstacles-v0", {}),
                                           ("LMRobot-R2-Obstacles-v0", {"obs_format": "goal"}),
                                           ("LMRobot-R1-v0", {"obs_format": "goal", "control": "torque"})])
def test_batch_is_bit_identical_with_obstacles_and_goal_format(env_id, kwargs):
    vec, ref = _pair(env_id, 2, AutoresetMode.NEXT_STEP, max_episode_steps=20, **kwargs)
    assert _run_both(vec, ref, 45) >= 4


def test_same_step_autoreset_gives_final_obs_and_info_like_sync():
    vec, ref = _pair("LMRobot-R2-v0", 3, AutoresetMode.SAME_STEP, max_episode_steps=15)
    assert _run_both(vec, ref, 40) >= 6
    obs, _, _, trunc, info = vec.step(vec.action_space.sample() * 0)
    for _ in range(20):
        obs, _, _, trunc, info = vec.step(vec.action_space.sample() * 0)
        if trunc.any():
            break
    assert trunc.any() and info["_final_obs"][trunc].all()
    i = int(np.flatnonzero(trunc)[0])
    assert info["final_obs"][i].shape == vec.single_observation_space.shape
    assert info["final_info"]["_distance"][i]


def test_oracle_drives_the_batch_to_success_with_terminations_like_single_envs():
    """The stroke oracle acts on the batch (batched predict); success terminations at
    different steps and their autoresets stay bit-identical to single envs."""
    vec, ref = _pair("LMRobot-R1-v0", 3, AutoresetMode.NEXT_STEP)
    oracle = make_oracle(vec, "stroke")
    obs, _ = vec.reset(seed=11)
    ref.reset(seed=11)
    done_at, start = [], np.ones(3, bool)
    for t in range(400):
        a, _ = oracle.predict(obs, episode_start=start)
        obs, r, term, trunc, info = vec.step(a)
        want = ref.step(a)
        assert _equal(obs, want[0]) and _equal(r, want[1]) and _equal(info, want[4])
        start = term | trunc
        done_at += [t] * int(term.sum())
        if len(done_at) >= 4:
            break
    assert len(done_at) >= 4 and len(set(done_at)) >= 2


def test_disabled_autoreset_needs_reset_mask():
    vec = gym.make_vec("LMRobot-R1-v0", 2, vectorization_mode="vector_entry_point",
                       autoreset_mode=AutoresetMode.DISABLED, max_episode_steps=3)
    vec.reset(seed=0)
    for _ in range(3):
        *_, trunc, _ = vec.step(np.zeros(vec.action_space.shape, np.float32))
    assert trunc.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        vec.step(np.zeros(vec.action_space.shape, np.float32))
    obs, info = vec.reset(options={"reset_mask": np.array([True, False])})
    assert info["_distance"].tolist() == [True, False]
    with pytest.raises(RuntimeError, match=r"\[1\]"):
        vec.step(np.zeros(vec.action_space.shape, np.float32))


def test_bad_input_raises_before_any_state_changes():
    vec = gym.make_vec("LMRobot-R3-v0", 2)
    assert isinstance(vec.unwrapped, LMRobotVectorEnv)          # the default mode for these ids
    vec.reset(seed=1)
    before = vec.call("get_state")
    bad = np.zeros(vec.action_space.shape, np.float32)
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"env\(s\) \[1\]"):
        vec.step(bad)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((3, 6), np.float32))
    assert vec.call("get_state") == before
    for kwargs, match in (({"num_envs": 0}, "num_envs"), ({"autoreset_mode": "sometimes"}, "autoreset_mode"),
                          ({"control": "force"}, "control"), ({"threads": 3}, "threads")):
        with pytest.raises(ValueError, match=match):
            lm_envs.vector.R3VectorEnv(**{"num_envs": 2, **kwargs})


def test_call_get_attr_set_attr_reach_the_single_envs():
    vec = gym.make_vec("LMRobot-R1-v0", 2)
    vec.reset(seed=4)
    for _ in range(5):
        vec.step(vec.action_space.sample())
    states = vec.call("get_state")
    ref = gym.make("LMRobot-R1-v0")
    ref.reset(seed=4)
    ref.unwrapped.set_state(states[1])
    vec.call("set_goal_range", (0.05, 0.5))
    assert vec.get_attr("goal_range") == ((0.05, 0.5), (0.05, 0.5))
    vec.set_attr("tolerance", [0.02, 0.03])
    assert vec.get_attr("tolerance") == (0.02, 0.03)
    a = vec.action_space.sample()
    obs, *_ = vec.step(a)
    want, *_ = ref.step(a[1])
    assert np.array_equal(obs[1], want)                           # the batch continues from its synced state


def test_render_gives_every_frame_and_spaces_are_gymnasium_batches():
    vec = gym.make_vec("LMRobot-R2-v0", 3, render_mode="rgb_array")
    obs, _ = vec.reset(seed=0)
    frames = vec.render()
    ref = gym.make_vec("LMRobot-R2-v0", 3, vectorization_mode="sync", render_mode="rgb_array")
    ref.reset(seed=0)
    assert isinstance(frames, tuple) and len(frames) == 3 and all(f.ndim == 3 and f.shape[2] == 3 for f in frames)
    assert all(np.array_equal(a, b) for a, b in zip(frames, ref.render()))     # as SyncVectorEnv
    assert vec.observation_space.shape == (3,) + vec.single_observation_space.shape
    assert obs in vec.observation_space and vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert vec.unwrapped.spec.id == "LMRobot-R2-v0" and math.isfinite(float(obs.sum()))


def test_gymnasium_vector_record_video_writes_a_video(tmp_path):
    pytest.importorskip("moviepy")
    RecordVideo = getattr(pytest.importorskip("gymnasium.wrappers.vector"), "RecordVideo", None)
    if RecordVideo is None:
        pytest.skip("Gymnasium 1.0 has no vector RecordVideo")

    vec = RecordVideo(gym.make_vec("LMRobot-R1-v0", 4, render_mode="rgb_array"), str(tmp_path), video_length=12)
    vec.reset(seed=0)
    for _ in range(14):
        vec.step(vec.action_space.sample())
    vec.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_gymnasium_vector_wrappers_work_on_the_batch():
    """Gymnasium 1.x has no vector-env checker; its vector wrappers are the clients:
    episode statistics and observation normalisation run on the batch as on sync."""
    from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

    vec, ref = _pair("LMRobot-R1-v0", 2, AutoresetMode.NEXT_STEP, max_episode_steps=10)
    vec, ref = (NormalizeObservation(RecordEpisodeStatistics(e)) for e in (vec, ref))
    obs, _ = vec.reset(seed=2)
    want, _ = ref.reset(seed=2)
    assert np.array_equal(obs, want)
    for _ in range(10):
        a = np.zeros(vec.action_space.shape, np.float32)
        out, exp = vec.step(a), ref.step(a)
        assert np.array_equal(out[0], exp[0]) and np.array_equal(out[1], exp[1])
    assert out[3].all() and np.array_equal(out[4]["episode"]["r"], exp[4]["episode"]["r"])


def test_the_speed_tables_read_another_versions_ratios_side_by_side():
    """lm-envs benchmark-envs --against: a reference run's Markdown rows are matched to
    this run's by their leading cells (single env, batch, PPO) and the speed-up is
    theirs / ours for ratios to the physics, ours / theirs for throughput."""
    from agents.commands.benchmark_envs import batched_rows, table_rows, with_reference

    ref = table_rows("| LMRobot-R1-v0 | torque | 6,561 | 3.7 | 1.70 |\n"
                     "| LMRobot-R1-v0 | torque | 1 | 8 | 1,505 | 12,036 | 1.48 |\n"
                     "| LMRobot-R1-v0 | native | 2 | 2,295 | 0.87 |\n| env | control | a | b | c |")
    assert len(ref) == 3
    assert with_reference("| LMRobot-R1-v0 | torque | 9,000 | 3.7 | 0.85 |", ref).endswith("| 1.70 | 2.00 |")
    assert with_reference("| LMRobot-R1-v0 | torque | 1 | 8 | 1 | 1 | 1.48 |", ref).endswith("| 1.48 | 1.00 |")
    assert with_reference("| LMRobot-R1-v0 | native | 2 | 2,500 | 1.74 |", ref, True).endswith("| 0.87 | 2.00 |")
    assert with_reference("| LMRobot-R2-v0 | mode | 1 | 1 | 1 |", ref).endswith("- | - |")
    (n, per_env, total, ratio), = batched_rows("LMRobot-R1-v0", "mode", (2,), 40)
    assert n == 2 and total == pytest.approx(2 * per_env) and ratio > 0.5
