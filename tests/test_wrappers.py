"""The agents' action/observation parametrisation (agents.wrappers)."""
import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401
from agents.wrappers import ContactCommand, RelativeObservation
from baselines import make_oracle
from lm_envs.observation import decode_observation, obs_fields
from lm_envs.robot import Mode

ENV_IDS = ["LMRobot-R1-v0", "LMRobot-R2-v0", "LMRobot-R3-v0"]


@pytest.mark.parametrize("method", ["stroke", "feedback"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_oracle_through_the_agent_parametrisation_still_succeeds(env_id, method):
    """agent_action inverts env_action: the oracle's actions, mapped into the agent's
    space and back, keep its modes and theta1 commands (FREE theta2 is the wrapper's
    clearance servo) and solve the same tasks."""
    env = ContactCommand(gym.make(env_id, max_episode_steps=1500))
    oracle = make_oracle(env_id, method)
    k = len(env.modes)
    assert env.action_space.shape == (k + 1,)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        oracle.reset()
        while True:
            expert, _ = oracle.predict(obs, deterministic=True)
            agent = env.agent_action(obs, expert)
            back = env.env_action(obs, agent)
            assert np.array_equal(back[:k], expert[:k])
            assert back[k] == pytest.approx(expert[k], abs=1e-5)
            if np.argmax(expert[:k]) != 0:     # contact command: inside the leaf-speed range
                assert abs(agent[k]) < 1.0 and back[k + 1] == 0.0
            obs, _, term, trunc, _ = env.step(agent)
            if term or trunc:
                break
        assert term, f"{env_id} task {seed} failed through the agent parametrisation"


def test_free_command_swings_theta1_with_the_foot_at_clearance():
    env = ContactCommand(gym.make("LMRobot-R1-v0"))
    clearance = env.model.params.clearance
    for th0, u in ((1.2, -0.5), (0.8, 0.5), (2.0, 0.5), (2.2, -0.5)):
        env.reset(seed=0, options={"start": {"theta1": th0}})
        for _ in range(8):
            obs, _, _, _, info = env.step(np.array([1.0, -1.0, u]))
            d = decode_observation("R1", obs)
            assert info["mode"] == Mode.FREE and abs(d["foot_height"] - clearance) < 0.01
        u_max = env.model.params.u_max                 # theta1 turns at u * u_max once lifted (~0.7 s of 0.8)
        assert d["theta1"] - th0 == pytest.approx(0.7 * u * u_max, abs=0.1)


def test_contact_command_is_a_leaf_speed():
    """A contact command of c drives d(delta)/dt to c * contact_speed, whatever theta1."""
    for th1 in (0.7, 1.1, 2.3):
        env = ContactCommand(gym.make("LMRobot-R1-v0"), contact_speed=0.5)
        env.reset(seed=0, options={"start": {"xi": 0.0, "theta1": th1}, "goal": {"xi": 1.5}})
        c = 0.2 if th1 < 1.5708 else -0.2    # head away from the fold
        speeds = []
        for _ in range(12):
            obs, _, _, _, info = env.step(np.array([-1.0, 1.0, c]))
            speeds.append(obs[obs_fields("R1").index("xi_dot")])
        assert info["mode"] == Mode.LOCOMOTION and info["slip"] < 1e-3
        assert np.mean(speeds[-4:]) == pytest.approx(0.1 * np.sign(c), rel=0.1)


def test_mode_hysteresis():
    env = ContactCommand(gym.make("LMRobot-R1-v0"), hysteresis=0.5)
    env.reset(seed=0)                                   # starts in LOCOMOTION, foot down
    _, _, _, _, info = env.step(np.array([0.3, 0.0, 0.0]))
    assert info["mode"] == Mode.LOCOMOTION              # FREE leads by 0.3 < 0.5: no switch
    _, _, _, _, info = env.step(np.array([0.6, 0.0, 0.0]))
    assert info["mode"] == Mode.FREE                    # leads by 0.6: switch
    _, _, _, _, info = env.step(np.array([0.0, 0.4, 0.0]))
    assert info["mode"] == Mode.FREE
    plain = ContactCommand(gym.make("LMRobot-R1-v0"), hysteresis=0.0)
    plain.reset(seed=0)
    assert plain.step(np.array([0.01, 0.0, 0.0]))[4]["mode"] == Mode.FREE


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_relative_observation_keeps_errors_drops_absolute_positions(env_id):
    raw = gym.make(env_id)
    env = RelativeObservation(ContactCommand(gym.make(env_id)))
    names = obs_fields(raw.unwrapped.robot)
    o_raw, _ = raw.reset(seed=5)
    o, _ = env.reset(seed=5)
    assert env.observation_space.shape == o.shape == (len(env.fields),)
    sliders = raw.unwrapped.sliders
    assert not set(env.fields) & (set(sliders) | {s + "_goal" for s in sliders})
    for i, f in enumerate(env.fields):
        assert o[i] == o_raw[names.index(f)]
    # translation invariance: same task shifted along the surface -> same observation
    start = {s: 0.3 for s in sliders}
    shifted = {s: -0.4 for s in sliders}
    a, _ = env.reset(seed=1, options={"start": dict(start, theta1=1.0), "goal": {s: 1.0 for s in sliders}})
    b, _ = env.reset(seed=1, options={"start": dict(shifted, theta1=1.0), "goal": {s: 0.3 for s in sliders}})
    np.testing.assert_allclose(a, b, atol=1e-5)


def test_relative_observation_fine_error_channel():
    """fine_scale adds tanh(error / fine_scale) per slider after the kept fields."""
    env = RelativeObservation(ContactCommand(gym.make("LMRobot-R3-v0")), fine_scale=0.05)
    plain = RelativeObservation(ContactCommand(gym.make("LMRobot-R3-v0")))
    assert env.fields == plain.fields + ("xi_error_fine", "alpha_error_fine")
    o, _ = env.reset(seed=2, options={"start": {"xi": 0.0, "alpha": 0.0}, "goal": {"xi": 0.01, "alpha": -1.0}})
    p, _ = plain.reset(seed=2, options={"start": {"xi": 0.0, "alpha": 0.0}, "goal": {"xi": 0.01, "alpha": -1.0}})
    assert env.observation_space.shape == o.shape and np.array_equal(o[:len(p)], p)
    assert o[-2] == pytest.approx(np.tanh(0.01 / 0.05), abs=1e-3)     # 1 cm: resolved
    assert o[-1] == pytest.approx(-1.0, abs=1e-6)                       # 1 m: saturated
    with pytest.raises(ValueError, match="fine_scale"):
        RelativeObservation(ContactCommand(gym.make("LMRobot-R3-v0")), fine_scale=0.0)


@pytest.mark.parametrize("env_id,u", [("LMRobot-R1-v0", 1.0), ("LMRobot-R1-v0", -1.0), ("LMRobot-R3-v0", 1.0)])
def test_relative_observation_stroke_room_reaches_zero_at_the_physics_guard(env_id, u):
    """stroke_room adds tanh(room / scale) to the fold and the edge guard: a stroke driven
    into a guard ends with that channel at ~0 when the controller reports the guard, the
    other channel open; the values are the model's leaf travel, and a batch maps row by row."""
    env = RelativeObservation(ContactCommand(gym.make(env_id)), stroke_room=0.1)
    assert env.fields[-2:] == ("fold_room", "edge_room")
    env.reset(seed=3)
    k = len(env.env.modes)
    a = -np.ones(k + 1, dtype=np.float32)
    a[1], a[k] = 1.0, u                               # LOCOMOTION, full contact command
    seen, obs, raw = np.zeros(2, dtype=bool), [], []
    for _ in range(150):
        o, *_, info = env.step(a)
        seen |= (info["fold_guard"], info["edge_guard"])
        obs.append(o)
        raw.append(env.env._obs)
    assert seen.sum() == 1                            # one guard stopped the stroke
    hit = int(np.argmax(seen))
    assert obs[-1][-2 + hit] < np.tanh(0.02 / 0.1) and obs[-1][-1 - hit] > 0.9
    assert obs[0][-2 + hit] > obs[-1][-2 + hit]
    m = env.model
    for t in (0.5, 1.0, 2.0, 2.6):
        fold, edge = env.rooms(t)
        lo, hi = m.contact_theta1_intervals()[0 if t < np.pi / 2 else 1]
        ends = (hi, lo) if t < np.pi / 2 else (lo, hi)
        assert (fold, edge) == (abs(m.delta_change(t, ends[0])), abs(m.delta_change(t, ends[1])))
        assert env.rooms(np.pi - t) == pytest.approx((fold, edge))     # symmetric about the fold
    assert env.rooms(0.1)[1] == 0.0 and env.rooms(0.5 * np.pi)[0] == 0.0
    np.testing.assert_array_equal(env.observation(np.stack(raw[::30])), np.stack(obs[::30]))
    with pytest.raises(ValueError, match="stroke_room"):
        RelativeObservation(ContactCommand(gym.make(env_id)), stroke_room=-1.0)


def test_wrappers_reject_bad_input():
    with pytest.raises(ValueError, match="contact_speed"):
        ContactCommand(gym.make("LMRobot-R1-v0"), contact_speed=0.0)
    with pytest.raises(ValueError, match="hysteresis"):
        ContactCommand(gym.make("LMRobot-R1-v0"), hysteresis=-1.0)
    with pytest.raises(ValueError, match="control='mode'"):
        ContactCommand(gym.make("LMRobot-R1-v0", control="torque"))
    with pytest.raises(ValueError, match="before"):
        ContactCommand(RelativeObservation(gym.make("LMRobot-R1-v0")))
    env = ContactCommand(gym.make("LMRobot-R1-v0"))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, 1.0, np.nan]))
    with pytest.raises(ValueError, match="3 finite"):
        env.step(np.zeros(4))


def test_agent_interface_matches_the_wrapped_env():
    """AgentInterface (what BC uses) gives the observation and env action the
    wrapper stack gives, at the same states."""
    from agents.config import load_hyperparams
    from agents.wrappers import AgentInterface

    for env_id in ("LMRobot-R1-v0", "LMRobot-R3-v0"):
        spec = [{"agents.wrappers.ContactCommand": {"contact_speed": 0.4, "hysteresis": 0.3}},
                "agents.wrappers.RelativeObservation"]
        iface = AgentInterface(env_id, spec)
        cc = ContactCommand(gym.make(env_id), contact_speed=0.4, hysteresis=0.3)
        env = RelativeObservation(cc)
        assert iface.observation_space == env.observation_space and iface.action_space == env.action_space
        rng = np.random.default_rng(0)
        obs, _ = env.reset(seed=3)
        for _ in range(60):
            raw = cc._obs
            np.testing.assert_array_equal(iface.observation(raw), obs)
            a = rng.uniform(-1, 1, env.action_space.shape)
            np.testing.assert_allclose(iface.env_action(raw, a), cc.env_action(raw, a), atol=1e-6)
            obs, *_ = env.step(a)
        o, back = iface.pairs(np.stack([raw, raw]), np.stack([cc.env_action(raw, a)] * 2))
        assert o.shape == (2,) + env.observation_space.shape and back.shape == (2,) + env.action_space.shape
    raw_iface = AgentInterface("LMRobot-R1-v0", [])
    assert raw_iface.action_space == gym.make("LMRobot-R1-v0").action_space
    for env_id in ENV_IDS:                 # the zoo config gives every agent this interface
        names = [next(iter(w)) if isinstance(w, dict) else w for w in load_hyperparams(env_id)["env_wrapper"]]
        assert names == ["agents.wrappers.ContactCommand", "agents.wrappers.MirrorSymmetry",
                         "agents.wrappers.RelativeObservation"]
    with pytest.raises(ValueError, match="not one of this project's classes"):
        AgentInterface("LMRobot-R1-v0", ["gymnasium.wrappers.ClipAction"])


def test_goal_curriculum_widens_training_goals():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from stable_baselines3.common.logger import Logger

    from agents.callbacks import GoalCurriculum

    venv = make_vec_env("LMRobot-R1-v0", n_envs=2, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))
    cb = GoalCurriculum(start=0.5, step=0.25, final=0.75, threshold=0.5, min_episodes=4, verbose=0)
    cb.init_callback(model)
    cb.on_training_start({}, {})
    assert venv.get_attr("goal_range") == [(0.05, 0.5)] * 2
    for ok in (True, False, True, False):        # 50 % >= threshold after 4 episodes
        cb.update_locals({"dones": [True, False], "infos": [{"is_success": ok}, {}]})
        cb.on_step()
    cb.on_rollout_end()
    assert venv.get_attr("goal_range") == [(0.05, 0.75)] * 2
    for ok in (True,) * 4:                       # at the final level: stays
        cb.update_locals({"dones": [True, True], "infos": [{"is_success": ok}] * 2})
        cb.on_step()
    cb.on_rollout_end()
    assert cb.goal_max == 0.75
    # the level is saved state: a new callback continues there, a foreign level is refused
    again = GoalCurriculum(start=0.5, step=0.25, final=0.75, verbose=0)
    again.restore(cb.state())
    assert again.goal_max == 0.75
    for bad in ({"goal_max": 1.0}, {"goal_max": True}, {}, [0.6]):
        with pytest.raises(ValueError, match="goal_max"):
            again.restore(bad)
    env = gym.make("LMRobot-R1-v0")
    env.unwrapped.set_goal_range((0.1, 0.3))
    for seed in range(20):
        _, info = env.reset(seed=seed)
        assert 0.1 - 1e-9 <= info["distance"] <= 0.3 + 1e-9
    with pytest.raises(ValueError, match="goal_range"):
        env.unwrapped.set_goal_range((0.5, 0.1))
    with pytest.raises(ValueError, match="GoalCurriculum"):
        GoalCurriculum(start=3.0, final=2.0)


def test_entropy_decay_sets_ppos_coefficient_by_the_step_count():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import Logger

    from agents.callbacks import EntropyDecay

    cb = EntropyDecay(initial=0.01, final=0.0, start=1000, end=3000)
    assert [cb.value(t) for t in (0, 1000, 2000, 3000, 10**6)] == pytest.approx([0.01, 0.01, 0.005, 0.0, 0.0])
    model = PPO("MlpPolicy", make_vec_env("LMRobot-R1-v0", n_envs=1, seed=0), n_steps=16, batch_size=16,
                ent_coef=0.01, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))
    cb.init_callback(model)
    model.num_timesteps = 2500                          # e.g. a resumed run: the schedule's value there
    cb.on_training_start({}, {})
    assert model.ent_coef == pytest.approx(0.0025)
    for bad in ({"start": 5, "end": 5}, {"final": -1.0}, {"initial": True}):
        with pytest.raises(ValueError, match="EntropyDecay"):
            EntropyDecay(**bad)


def test_theta2_rate_holds_the_foot_height():
    """RobotModel.theta2_rate_at_constant_height: d(height)/dt = 0 to first order."""
    from lm_envs.robot import RobotModel
    import lm_envs as le

    model = RobotModel("R1", le.RobotParams())
    dt = 1e-6
    for th1, th2 in ((0.8, -1.2), (2.0, 1.0), (1.2, -2.5)):
        w2 = model.theta2_rate_at_constant_height(th1, th2, 1.0)
        h0 = model.foot_height(th1, th2)
        h1 = model.foot_height(th1 + dt, th2 + w2 * dt)
        assert abs(h1 - h0) / dt < 1e-4


def _mirror_task(model_sliders, rng):
    th = float(rng.uniform(0.7, 1.4))
    start = {s: float(rng.uniform(-0.5, 0.5)) for s in model_sliders}
    goal = {s: float(rng.uniform(-1.0, 1.0)) for s in model_sliders}
    mirrored = ({"start": {**{s: -v for s, v in start.items()}, "theta1": np.pi - th},
                 "goal": {s: -v for s, v in goal.items()}})
    return {"start": {**start, "theta1": th}, "goal": goal}, mirrored


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_mirror_is_a_symmetry_of_the_physics(env_id):
    """x -> -x maps trajectories to trajectories: a task and its reflection, driven by
    reflected commands (mode scores kept, u negated) through 12 s of free, contact and
    mode switches, stay reflections of each other in Pymunk to float32 rounding (2.5e-6
    measured; bound 2e-5), so the canonical observations MirrorSymmetry shows the agent
    are the same."""
    from agents.wrappers import MirrorSymmetry

    env_a, env_b = ContactCommand(gym.make(env_id)), ContactCommand(gym.make(env_id))
    mirror = MirrorSymmetry(ContactCommand(gym.make(env_id)))
    k = len(env_a.modes)
    rng = np.random.default_rng(0)
    for _ in range(2):
        task, reflected = _mirror_task(env_a.unwrapped.sliders, rng)
        obs_a, _ = env_a.reset(options=task)
        obs_b, _ = env_b.reset(options=reflected)
        assert mirror.mirrored(obs_a) != mirror.mirrored(obs_b)
        for t in range(120):
            if t % 30 == 0:
                u = rng.choice([-1.0, 1.0]) * rng.uniform(0.3, 0.8)
            a = rng.uniform(-1, 1, k + 1).astype(np.float32)
            if t % 30 < 20:                                  # 2 s pushing in a contact mode, 1 s of random scores
                a[:k] = -1.0
                a[1 + (t // 30) % (k - 1)] = 1.0
                a[k] = u + 0.1 * a[k]
            b = a.copy()
            b[k] = -b[k]
            obs_a, *_ = env_a.step(a)
            obs_b, *_ = env_b.step(b)
            np.testing.assert_allclose(mirror.observation(obs_a), mirror.observation(obs_b), atol=2e-5)
        d = decode_observation(env_id, obs_a)
        moved = max(abs(float(d[s]) - task["start"][s]) for s in env_a.unwrapped.sliders)
        assert moved > 0.05, "the check needs motion of the sliders"


@pytest.mark.parametrize("env_id", ["LMRobot-R1-v0", "LMRobot-R3-v0"])
def test_mirror_symmetry_wrapper(env_id):
    """The agent sees only states with summed error >= 0, the reflection of a state is
    its own, its command is negated on the way to the env, and AgentInterface (BC) agrees."""
    from agents.wrappers import AgentInterface, MirrorSymmetry

    names = obs_fields(env_id.split("-")[1])
    errors = [i for i, n in enumerate(names) if n.endswith("_error")]
    spec = [{"agents.wrappers.ContactCommand": {"contact_speed": 0.5, "hysteresis": 0.5}},
            "agents.wrappers.MirrorSymmetry", {"agents.wrappers.RelativeObservation": {"fine_scale": 0.05}}]
    iface = AgentInterface(env_id, spec)
    cc = ContactCommand(gym.make(env_id))
    mirror = MirrorSymmetry(cc)
    env = RelativeObservation(mirror, fine_scale=0.05)
    k = len(cc.modes)
    rng = np.random.default_rng(1)
    seen = set()
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        for _ in range(15):
            raw = cc._obs
            shown = mirror.observation(raw)
            assert shown[errors].sum() >= 0.0
            th1 = raw[names.index("theta1")]
            assert shown[names.index("theta1")] == pytest.approx(np.pi - th1 if mirror.mirrored(raw) else th1, abs=1e-5)
            seen.add(mirror.mirrored(raw))
            np.testing.assert_array_equal(iface.observation(raw), obs)
            a = rng.uniform(-1, 1, k + 1).astype(np.float32)
            inner = mirror.env_action(raw, a)
            assert np.array_equal(inner[:k], a[:k]) and inner[k] == (-a[k] if mirror.mirrored(raw) else a[k])
            np.testing.assert_allclose(iface.env_action(raw, a), cc.env_action(raw, inner), atol=1e-6)
            np.testing.assert_allclose(mirror.agent_action(raw, inner), a)
            obs, *_ = env.step(a)
    assert seen == {True, False}
    with pytest.raises(ValueError, match="before"):
        MirrorSymmetry(RelativeObservation(ContactCommand(gym.make(env_id))))
    with pytest.raises(ValueError, match="obs_format in \\['flat'\\]"):
        MirrorSymmetry(gym.make(env_id, obs_format="goal"))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_mirror_is_a_symmetry_of_the_physics_in_torque_control(env_id):
    """The same in torque control: a task and its reflection, driven by negated joint
    torques (R3's brake scores kept), stay reflections in Pymunk, so MirrorSymmetry
    shows the agent the same observation (to 1e-4 relative: random torques spin the
    light arm at up to ~20 rad/s, where float32 rounding grows to ~1e-4 absolute; a
    wrong sign is O(1))."""
    from agents.wrappers import MirrorSymmetry

    env_a, env_b = gym.make(env_id, control="torque"), gym.make(env_id, control="torque")
    mirror = MirrorSymmetry(gym.make(env_id, control="torque"))
    n = env_a.action_space.shape[0]
    rng = np.random.default_rng(1)
    task, reflected = _mirror_task(env_a.unwrapped.sliders, rng)
    obs_a, _ = env_a.reset(options=task)
    obs_b, _ = env_b.reset(options=reflected)
    assert mirror.mirrored(obs_a) != mirror.mirrored(obs_b)
    for _ in range(60):
        a = rng.uniform(-1, 1, n).astype(np.float32)
        b = a.copy()
        b[:2] = -b[:2]
        obs_a, *_ = env_a.step(a)
        obs_b, *_ = env_b.step(b)
        np.testing.assert_allclose(mirror.observation(obs_a), mirror.observation(obs_b), rtol=1e-4, atol=1e-4)
    action = np.linspace(-0.5, 0.5, n).astype(np.float32)
    flipped = mirror.env_action(obs_b if mirror.mirrored(obs_b) else obs_a, action)
    assert np.array_equal(flipped[:2], -action[:2]) and np.array_equal(flipped[2:], action[2:])
