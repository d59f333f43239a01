"""Oracle policies in the Pymunk envs: API, executor transitions, success."""
import gymnasium as gym
import numpy as np
import pytest

import lm_envs
from baselines import make_oracle
from lm_envs import Mode

# CI-sized seeded task sets (the 500-task figures are `pytest -m slow` and the README)
SMALL = {"stroke": 12, "bracket": 3}


def run(env, policy, seed, max_steps=None):
    obs, info = env.reset(seed=seed)
    policy.reset()
    phases, modes, slip = set(), set(), 0.0
    strata = [info["stratum"]]
    for _ in range(max_steps or 10 ** 6):
        action, _ = policy.predict(obs)
        assert env.action_space.contains(action)
        obs, r, term, trunc, info = env.step(action)
        phases.add(info["phase"])
        strata.append(info["stratum"])
        modes.add(info["mode"])
        slip += info["slip"]
        if term or trunc:
            break
    run.strata = strata
    return term, info, phases, modes, slip


@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
@pytest.mark.parametrize("method", ["stroke", "bracket"])
def test_oracle_success_small_seeded_set(env_id, method):
    env = gym.make(env_id)
    policy = make_oracle(env, method)
    n = SMALL[method]
    wins = 0
    for seed in range(1000, 1000 + n):
        term, info, *_ = run(env, policy, seed)
        wins += term
    assert wins == n
    assert np.median(policy.plan_times) < 5e-3


def test_executor_goes_through_liftoff_and_touchdown():
    env = gym.make("LMRobot-R1-v0")
    policy = make_oracle(env, "bracket")
    term, info, phases, modes, slip = run(env, policy, 3)
    assert term
    assert {"CONTACT", "FREE", "TOUCHDOWN"} <= phases   # lift-off ends within a step
    s = run.strata
    liftoffs = sum(a == "S1" and b == "S0" for a, b in zip(s, s[1:]))
    touchdowns = sum(a == "S0" and b == "S1" for a, b in zip(s, s[1:]))
    assert liftoffs >= 4 and touchdowns >= 4
    assert modes == {Mode.FREE, Mode.LOCOMOTION}
    assert slip < 0.01


def test_r3_oracle_uses_both_contact_modes():
    env = gym.make("LMRobot-R3-v0")
    policy = make_oracle(env, "stroke")
    term, info, phases, modes, _ = run(env, policy, 0, )
    assert term and {Mode.LOCOMOTION, Mode.MANIPULATION} <= modes


def test_batched_predict_and_sb3_evaluate_policy():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    venv = make_vec_env("lm_envs:LMRobot-R2-v0", n_envs=2, seed=0)
    policy = make_oracle("LMRobot-R2-v0", "stroke")
    obs = venv.reset()
    actions, state = policy.predict(obs, episode_start=np.ones(2, bool))
    assert actions.shape == (2, 4) and state is None
    mean, std = evaluate_policy(policy, venv, n_eval_episodes=4, return_episode_rewards=False)
    assert mean > 5.0   # progress + success bonus on every episode
    venv.close()


@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
def test_feedback_oracle_success_small_seeded_set(env_id):
    env = gym.make(env_id)
    policy = make_oracle(env, "feedback")
    wins, modes = 0, set()
    for seed in range(1000, 1000 + SMALL["stroke"]):
        term, info, phases, m, slip = run(env, policy, seed)
        wins += term
        modes |= m
        assert slip < 0.01
    assert wins == SMALL["stroke"]
    assert set(env.unwrapped.model.contact_modes) - {Mode.LOCO_MANIP} <= modes


@pytest.mark.parametrize("env_id", ["LMRobot-R1-v0", "LMRobot-R3-v0"])
def test_feedback_oracle_is_a_function_of_the_observation(env_id):
    """Along an episode, the running feedback oracle and a fresh one (no history) give
    the same action at every step; the plan-following oracle does not (its plan is
    hidden state), which shows the comparison can tell them apart."""
    env = gym.make(env_id)
    for method in ("feedback", "stroke"):
        policy = make_oracle(env, method)
        obs, _ = env.reset(seed=5)
        policy.reset()
        differs = 0
        for _ in range(2000):
            action, _ = policy.predict(obs)
            fresh, _ = make_oracle(env, method).predict(obs)
            differs += not np.array_equal(action, fresh)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        assert term
        if method == "feedback":
            assert differs == 0
        else:
            assert differs > 0


@pytest.mark.parametrize("method", ["stroke", "feedback"])
def test_oracles_meet_a_tighter_env_tolerance(method):
    """make_oracle(env) holds within 0.4 of the env's tolerance (8 mm at the default
    2 cm): with tolerance=5 mm a fixed 8 mm hold would stop short of success."""
    env = gym.make("LMRobot-R3-v0", tolerance=0.005, max_episode_steps=1500)
    policy = make_oracle(env, method)
    assert policy.hold_tolerance == pytest.approx(0.002)
    assert make_oracle("LMRobot-R3-v0", method).hold_tolerance == pytest.approx(0.008)
    for seed in (1, 2, 3):
        term, info, *_ = run(env, policy, seed)
        assert term, info


def test_oracle_from_goal_observations():
    env = gym.make("LMRobot-R1-v0", obs_format="goal")
    term, *_ = run(env, make_oracle(env, "stroke"), 11)
    assert term


def test_make_oracle_rejects_bad_input():
    with pytest.raises(ValueError, match="method"):
        make_oracle("LMRobot-R1-v0", method="rrt")
    with pytest.raises(ValueError, match="control='mode'"):
        make_oracle(gym.make("LMRobot-R1-v0", control="torque"))
    with pytest.raises(ValueError, match="unknown robot"):
        make_oracle("LMRobot-R9-v0")
    with pytest.raises(ValueError, match="acts through the env's own contact-mode actions"):
        from agents.config import load_hyperparams, wrapper_fn
        make_oracle(wrapper_fn(load_hyperparams("LMRobot-R1-v0")["env_wrapper"])(gym.make("LMRobot-R1-v0")))


@pytest.mark.parametrize("kind", ["sync", "async", "sb3"])
def test_make_oracle_from_vector_envs_uses_their_params(kind):
    """Oracles built from Gymnasium Sync/Async vector envs and SB3 VecEnvs act on
    their batches with the envs' own RobotParams and tolerance."""
    params = {"tau_max": 1.5, "mu": 0.6}
    make = lambda: gym.make("LMRobot-R1-v0", params=params, tolerance=0.015, max_episode_steps=400)  # noqa: E731
    if kind == "sb3":
        from stable_baselines3.common.vec_env import DummyVecEnv
        venv = DummyVecEnv([make, make])
    else:
        cls = gym.vector.SyncVectorEnv if kind == "sync" else gym.vector.AsyncVectorEnv
        venv = cls([make, make])
    oracle = make_oracle(venv, "stroke")
    assert oracle.model.params.tau_max == 1.5 and oracle.model.params.mu == 0.6
    assert oracle.hold_tolerance == pytest.approx(0.4 * 0.015)
    obs = venv.reset(seed=3)[0] if kind != "sb3" else venv.reset()
    actions, _ = oracle.predict(obs, episode_start=np.ones(2, bool))
    assert actions.shape == (2, 4)
    venv.close()


def test_make_oracle_from_an_id_uses_its_registered_kwargs():
    gym.register("LMRobot-R1-Test-v0", entry_point="lm_envs.robots:R1Env",
                 kwargs={"params": {"mu": 0.7}, "tolerance": 0.01})
    try:
        oracle = make_oracle("LMRobot-R1-Test-v0")
        assert oracle.model.params.mu == 0.7 and oracle.hold_tolerance == pytest.approx(0.004)
    finally:
        del gym.registry["LMRobot-R1-Test-v0"]


@pytest.mark.slow
@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
@pytest.mark.parametrize("method", ["stroke", "bracket"])
def test_oracle_success_500_tasks(env_id, method):
    env = gym.make(env_id)
    policy = make_oracle(env, method)
    wins = sum(run(env, policy, seed)[0] for seed in range(500))
    assert wins >= 495


@pytest.mark.slow
@pytest.mark.parametrize("env_id", list(lm_envs.ENV_IDS))
def test_feedback_oracle_success_500_tasks(env_id):
    env = gym.make(env_id)
    policy = make_oracle(env, "feedback")
    wins = sum(run(env, policy, seed)[0] for seed in range(500))
    assert wins >= 495


@pytest.mark.parametrize("env_id,method", [("LMRobot-R1-v0", "stroke"), ("LMRobot-R3-v0", "feedback"),
                                           ("LMRobot-R2-v0", "dynamic"), ("LMRobot-R1-Obstacles-v0", "geometric")])
def test_an_oracle_labels_any_state_as_it_would_start_from_it(env_id, method):
    """label(obs) plans afresh from the observation alone: at a task's start it is the
    action predict gives there, and it leaves predict's own executors alone."""
    from baselines import oracle_env_kwargs

    env = gym.make(env_id, **oracle_env_kwargs(method))
    oracle = make_oracle(env, method)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        fresh = make_oracle(env, method)
        assert np.array_equal(oracle.label(obs), fresh.predict(obs, episode_start=np.array([True]))[0])
    assert oracle.executors == []
    batch = np.stack([env.reset(seed=s)[0] for s in (2, 3)])
    assert oracle.label(batch).shape == (2,) + env.action_space.shape
