"""Gymnasium / SB3 conformance, determinism, input validation, rendering, vector envs."""
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import lm_envs
from lm_envs import Mode, decode_observation

ENV_IDS = list(lm_envs.ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("control", ["mode", "torque"])
@pytest.mark.parametrize("obs_format", ["flat", "goal"])
def test_checkers(env_id, control, obs_format):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, control=control, obs_format=obs_format)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    env.close()


def test_registration_via_module_prefix():
    env = gym.make("lm_envs:LMRobot-R3-v0")
    assert env.spec.max_episode_steps == lm_envs.MAX_EPISODE_STEPS["R3"]
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_actions_identical(env_id):
    def rollout(seed):
        env = gym.make(env_id)
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(500):
            obs, *_ = env.step(env.action_space.sample())
            out.append(obs)
        env.close()
        return np.array(out)

    a, b = rollout(7), rollout(7)
    assert np.array_equal(a, b)
    c = rollout(8)
    assert not np.array_equal(a[0], c[0]), "another seed must give another task"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeds_give_different_tasks(env_id):
    env = gym.make(env_id)
    goals = {tuple(decode_observation(env_id, env.reset(seed=s)[0])[k].item()
                   for k in env.unwrapped.sliders) for s in range(20)}
    assert len(goals) == 20


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_encode_decode_roundtrip(env_id):
    env = gym.make(env_id).unwrapped
    for mode in env.modes:
        a = env.encode_action(mode, (0.4, -1.2))
        assert a.shape == env.action_space.shape and env.action_space.contains(a)
        m, u = env.decode_action(a)
        assert m == mode and np.allclose(u, (0.4, -1.2), atol=1e-6)
    bad = {"R1": Mode.MANIPULATION, "R2": Mode.LOCOMOTION, "R3": 7}[env.robot]
    with pytest.raises(ValueError, match="not allowed"):
        env.encode_action(bad, (0, 0))
    with pytest.raises(ValueError, match="finite"):
        env.encode_action(env.modes[0], (np.nan, 0))


def test_decode_observation_fields_and_batches():
    env = gym.make("LMRobot-R3-v0")
    obs, _ = env.reset(seed=0)
    d = decode_observation("LMRobot-R3-v0", obs)
    assert d["mode"] == Mode.LOCOMOTION and d["contact"] == 1.0
    assert abs(d["xi_error"] - (d["xi_goal"] - d["xi"])) < 1e-6
    batch = decode_observation(env, np.stack([obs, obs]))
    assert batch["theta1"].shape == (2,)
    genv = gym.make("LMRobot-R3-v0", obs_format="goal")
    gobs, _ = genv.reset(seed=0)
    g = decode_observation("R3", gobs)
    assert np.isclose(g["alpha_goal"], d["alpha_goal"])
    with pytest.raises(ValueError, match="fields"):
        decode_observation("R1", obs)


def test_goal_compute_reward_vectorised():
    env = gym.make("LMRobot-R3-v0", obs_format="goal")
    obs, _ = env.reset(seed=1)
    obs2, r, *_ = env.step(env.action_space.sample())
    assert np.isclose(r, env.unwrapped.compute_reward(obs2["achieved_goal"], obs2["desired_goal"], {}))
    ach = np.zeros((5, 2))
    des = np.ones((5, 2))
    assert np.allclose(env.unwrapped.compute_reward(ach, des, [{}] * 5), -math.sqrt(2))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_bad_actions_raise(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match="NaN or inf"):
        env.step(np.full(n, np.nan))
    with pytest.raises(ValueError, match="inf"):
        env.step(np.r_[np.inf, np.zeros(n - 1)])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(n + 1))
    with pytest.raises(ValueError, match="numeric"):
        env.step("left")


def test_bad_options_and_kwargs_raise():
    with pytest.raises(ValueError, match="control"):
        gym.make("LMRobot-R1-v0", control="velocity")
    with pytest.raises(ValueError, match="obs_format"):
        gym.make("LMRobot-R1-v0", obs_format="pixels")
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("LMRobot-R1-v0", render_mode="ansi")
    with pytest.raises(ValueError, match="unknown RobotParams"):
        gym.make("LMRobot-R1-v0", params={"mass": 3})
    with pytest.raises(ValueError, match="tau_max"):
        gym.make("LMRobot-R1-v0", params={"tau_max": -1})
    with pytest.raises(ValueError, match="unknown argument.*valid"):
        gym.make("LMRobot-R1-v0", colour="red")
    env = gym.make("LMRobot-R1-v0")
    with pytest.raises(ValueError, match="alpha"):
        env.reset(options={"goal": {"alpha": 1.0}})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"target": {}})
    with pytest.raises(ValueError, match="finite"):
        env.reset(options={"start": {"xi": float("nan")}})
    with pytest.raises(ValueError, match="theta1"):
        env.reset(options={"start": {"theta1": 3.5}})


def test_options_set_start_and_goal():
    env = gym.make("LMRobot-R3-v0")
    obs, _ = env.reset(seed=0, options={"start": {"xi": 0.3, "alpha": -0.2, "theta1": 1.0},
                                       "goal": {"xi": 1.0, "alpha": -1.0}})
    d = decode_observation("R3", obs)
    assert abs(d["xi"] - 0.3) < 1e-3 and abs(d["alpha"] + 0.2) < 1e-3
    assert abs(d["theta1"] - 1.0) < 1e-2
    assert d["xi_goal"] == pytest.approx(1.0) and d["alpha_goal"] == pytest.approx(-1.0)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rgb_array_headless_and_double_close(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (360, 640, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # something is drawn
    env.close()
    env.close()


def test_info_keys_every_step():
    env = gym.make("LMRobot-R3-v0")
    _, info = env.reset(seed=0)
    keys = {"is_success", "distance", "mode", "stratum", "contact", "contact_force",
            "friction_margin", "slip", "torque"}
    assert keys <= set(info)
    for _ in range(20):
        *_, info = env.step(env.action_space.sample())
        assert keys <= set(info)
        assert info["stratum"] in ("S0", "S1")


def test_vector_envs_step():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = gym.vector.AsyncVectorEnv([lambda: gym.make("lm_envs:LMRobot-R3-v0")] * 2)
    venv.reset(seed=0)
    for _ in range(5):
        obs, r, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs.shape == (2, 18) and np.all(np.isfinite(obs))
    venv.close()
    sb = SubprocVecEnv([lambda: gym.make("lm_envs:LMRobot-R1-v0")] * 2)
    sb.reset()
    for _ in range(5):
        obs, r, done, infos = sb.step(np.stack([sb.action_space.sample() for _ in range(2)]))
    assert obs.shape == (2, 12) and np.all(np.isfinite(obs))
    sb.close()


def test_human_render_opens_window_lazily():
    """With SDL's dummy video driver (set in conftest) the human window works headless."""
    env = gym.make("LMRobot-R2-v0", render_mode="human")
    assert env.metadata["render_fps"] == env.unwrapped.params.control_hz
    env.reset(seed=0)
    assert env.unwrapped._renderer is None          # nothing opened before the first frame
    env.step(env.action_space.sample())             # human mode renders every step
    assert env.unwrapped._renderer.window is not None
    env.close()
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_goal_env_passes_sb3_check_env(env_id):
    """SB3's checker calls env.compute_reward on the env it is given: a goal env made by
    gym.make passes with GoalEnvAPI on top (Gymnasium 1.x wrappers do not forward
    attributes; the registrations carry no extra wrapper, as gym.make_vec's native
    batch requires); HER finds it through get_wrapper_attr. A flat env must not look
    like a goal env."""
    from stable_baselines3.common.env_checker import check_env

    from lm_envs.wrappers import GoalEnvAPI

    goal = GoalEnvAPI(gym.make(env_id, obs_format="goal"))
    check_env(goal)
    assert callable(goal.compute_reward)
    assert callable(gym.make(env_id, obs_format="goal").get_wrapper_attr("compute_reward"))
    flat = GoalEnvAPI(gym.make(env_id))
    check_env(flat)
    assert not hasattr(flat, "compute_reward")


def test_her_trains_on_the_goal_env_with_a_short_episode_limit():
    """The documented HER set-up: max_episode_steps below learning_starts."""
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make("LMRobot-R1-v0", obs_format="goal", max_episode_steps=50)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, learning_starts=100, device="cpu",
                policy_kwargs={"net_arch": [16, 16]}, seed=0)
    model.learn(160)
    assert model.num_timesteps == 160 and model.replay_buffer.size() == 160   # sampled after 3 episodes ended


def test_reward_terms_in_info_sum_to_the_reward_and_weights_are_kwargs():
    env = gym.make("LMRobot-R1-v0", control="torque")
    heavy = gym.make("LMRobot-R1-v0", control="torque", slip_weight=1000.0, effort_weight=0.0)
    env.reset(seed=1), heavy.reset(seed=1)
    rng = np.random.default_rng(0)
    terms = ("reward_progress", "reward_success", "reward_slip", "reward_effort")
    for _ in range(40):
        a = rng.uniform(-1, 1, 2).astype(np.float32)
        _, r, *_, info = env.step(a)
        _, rh, *_, ih = heavy.step(a)
        assert r == pytest.approx(sum(info[t] for t in terms), abs=1e-12)
        assert ih["reward_slip"] == pytest.approx(10 * info["reward_slip"]) and ih["reward_effort"] == 0.0
        assert info["slip_event"] == (info["slip"] > lm_envs.SLIP_EVENT)
    with pytest.raises(ValueError, match="slip_weight"):
        gym.make("LMRobot-R1-v0", slip_weight=-1.0)


def test_torque_control_reports_the_realised_contact_mode():
    """In torque control info['mode'] is the mode the physics is in: R3's brake scores
    in contact select it (base released: LOCOMOTION, platform: MANIPULATION, both:
    LOCO_MANIP, none: FREE), and R1 in contact is LOCOMOTION."""
    from lm_envs.robot import Mode

    env = gym.make("LMRobot-R3-v0", control="torque")
    env.reset(seed=0)
    for brakes, mode in (((-1, 1), Mode.LOCOMOTION), ((1, -1), Mode.MANIPULATION), ((-1, -1), Mode.LOCO_MANIP),
                         ((1, 1), Mode.FREE)):
        _, _, _, _, info = env.step(np.array([0.0, 0.0, *brakes], dtype=np.float32))
        assert info["contact"] and info["mode"] == mode
    r1 = gym.make("LMRobot-R1-v0", control="torque")
    r1.reset(seed=0)
    assert r1.step(np.zeros(2, np.float32))[4]["mode"] == Mode.LOCOMOTION


def test_the_compiled_task_numbers_are_the_task_rules_bit_for_bit():
    """lm_envs.task's rules (plain floats) and their compiled form in
    lm_envs._task_rows.score: the same success, distance, friction margin and reward
    terms bit for bit, on random errors, speeds, contacts and forces."""
    from lm_envs import _kernel as K
    from lm_envs import _task_rows as TR
    from lm_envs import task as T

    rng = np.random.default_rng(3)
    w = T.RewardWeights(success_bonus=7.0)
    task = T.TaskConfig(weights=w)
    sliders, speeds = TR.slider_columns(("xi", "alpha"))
    row, released = TR.task_row(task, 0.6), np.zeros(4, dtype=np.int64)
    seen = set()
    for _ in range(300):
        x, s, c = np.zeros(K.N_STATE), np.zeros(K.N_STATS), np.zeros(K.N_CTL)
        x[sliders] = rng.normal(0, 0.02, 2)
        x[speeds] = rng.normal(0, 0.01, 2)
        x[K.X_TOUCH] = float(rng.random() < 0.7)
        x[K.X_FT], x[K.X_FN] = rng.normal(0, 0.5), abs(rng.normal(0, 1)) * (rng.random() < 0.9)
        s[K.S_SLIP], s[K.S_EFFORT] = rng.uniform(0, 2e-3), rng.uniform(0, 1)
        goal, prev, out = np.zeros(2), rng.uniform(0, 2), np.zeros(TR.N_INFO)
        dist = TR.score(x, s, c, goal, prev, sliders, speeds, row, True, released, out)
        err, vel = [0.0 - x[q] for q in sliders], [x[q] for q in speeds]
        ok = T.is_success(err, vel, task.tolerance, task.velocity_tolerance)
        terms = T.reward_terms([w.progress_weight, w.success_bonus, w.slip_weight, w.effort_weight], prev,
                               T.distance(err), ok, s[K.S_SLIP], s[K.S_EFFORT])
        assert dist == T.distance(err) == out[TR.I_DIST] and bool(out[TR.I_SUCCESS]) == ok
        assert tuple(out[TR.I_R_PROGRESS:TR.I_R_EFFORT + 1]) == terms and out[TR.I_REWARD] == T.dense_reward(*terms)
        assert out[TR.I_MARGIN] == T.friction_margin(bool(x[K.X_TOUCH]), x[K.X_FT], x[K.X_FN], 0.6)
        assert bool(out[TR.I_SLIP_EVENT]) == (s[K.S_SLIP] > T.SLIP_EVENT)
        seen.add((ok, out[TR.I_MARGIN] < 1.0))
    assert len(seen) == 4                       # success and failure, with and without a friction margin
    with pytest.raises(ValueError, match="slip_weight must be a finite number >= 0"):
        T.RewardWeights(slip_weight=-1.0)
    with pytest.raises(ValueError, match="slip_weight"):
        gym.make("LMRobot-R1-v0", slip_weight=float("nan"))


def test_task_keywords_fill_one_frozen_task_config():
    """gym.make's task kwargs become env.task (a frozen TaskConfig), which rebuilds the
    same env; bad values are refused with the field's name."""
    import dataclasses

    from lm_envs import TaskConfig

    env = gym.make("LMRobot-R2-v0", goal_range=(0.1, 1.5), tolerance=0.03, slip_weight=50.0).unwrapped
    assert env.task == TaskConfig.from_kwargs(goal_range=(0.1, 1.5), tolerance=0.03, slip_weight=50.0)
    assert env.task.weights.slip_weight == 50.0 and env.tolerance == 0.03 and env.goal_range == (0.1, 1.5)
    again = gym.make("LMRobot-R2-v0", **env.task.as_kwargs()).unwrapped
    assert again.task == env.task
    with pytest.raises(dataclasses.FrozenInstanceError):
        env.task.tolerance = 1.0
    for bad, match in (({"tolerance": 0.0}, "tolerance and velocity_tolerance must be > 0"),
                       ({"goal_range": (-1.0, 1.0)}, "non-negative"), ({"theta1_range": "ab"}, "theta1_range"),
                       ({"start_range": float("inf")}, "start_range"), ({"effort_weight": -1}, "effort_weight")):
        with pytest.raises(ValueError, match=match):
            TaskConfig.from_kwargs(**bad)
