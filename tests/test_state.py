"""Exact state restore, copies of envs, and validation of states, starts and params."""
import collections
import copy
import json
import math
import pickle
import re

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest

import lm_envs
from lm_envs import Mode

ENV_IDS = lm_envs.ENV_IDS


def _sticky_actions(space, rng, n, hold):
    out, a = [], None
    for i in range(n):
        if i % hold == 0:
            a = rng.uniform(-1, 1, space.shape).astype(np.float32)
        out.append(a)
    return out


def _same(a, b):
    if isinstance(a, dict):
        return all(np.array_equal(a[k], b[k]) for k in a)
    return np.array_equal(a, b)


def _info_values(info):
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in info.items()}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("control", ["mode", "torque"])
@pytest.mark.parametrize("obs_format", ["flat", "goal"])
def test_set_state_continues_the_original_rollout_bit_for_bit(env_id, control, obs_format):
    """Snapshots taken all along sticky random rollouts (contact, free flight,
    touch-down and lift-off in mode control; contact, separation and re-contact in
    torque control) continue exactly as the original env did: observations,
    rewards and infos, 12 steps on, every snapshot."""
    env = gym.make(env_id, control=control, obs_format=obs_format).unwrapped
    covered = collections.Counter()
    for seed in range(3):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        actions = _sticky_actions(env.action_space, rng, 90, hold=int(rng.integers(2, 9)))
        snaps, traj = {}, []
        for k, a in enumerate(actions):
            if k % 5 == 1:
                st = env.get_state()
                json.loads(json.dumps(st, default=int))           # plain data: it can be recorded
                snaps[k] = st
                covered[env._ctl.phase.name] += 1
                covered["cached contact"] += any(age > 0 for _, _, age, _, _ in st["physics"]["arbiters"])
                covered["live contact"] += any(age == 0 for _, _, age, _, _ in st["physics"]["arbiters"])
            traj.append(env.step(a))
        for k, st in snaps.items():
            env.set_state(copy.deepcopy(st))
            horizon = len(actions) if k == 1 else k + 12      # the first snapshot: to the end (89 steps)
            for j in range(k, min(horizon, len(actions))):
                obs, rew, term, trunc, info = env.step(actions[j])
                ref = traj[j]
                assert _same(obs, ref[0]) and rew == ref[1] and term == ref[2], (seed, k, j)
                assert _info_values(info) == _info_values(ref[4])
    assert covered["live contact"] > 0
    if control == "mode":
        assert covered["FREE"] and covered["TOUCHDOWN"] and covered["CONTACT"]


def test_restore_replays_a_cached_contact_after_separation():
    """Chipmunk keeps a separated pair's contact impulses for a few substeps; a
    snapshot taken then must carry them (found on R1 torque, seed 1, step 4)."""
    found = 0
    env = gym.make("LMRobot-R2-v0", control="torque").unwrapped
    for seed in range(12):
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        actions = _sticky_actions(env.action_space, rng, 60, hold=3)
        for k, a in enumerate(actions):
            st = env.get_state()
            if any(age > 0 for _, _, age, _, _ in st["physics"]["arbiters"]):
                found += 1
                ref = [env.step(b)[0] for b in actions[k:k + 10]]
                env.set_state(st)
                assert all(np.array_equal(x, env.step(b)[0]) for x, b in zip(ref, actions[k:k + 10]))
                break
            env.step(a)
    assert found >= 2


@pytest.mark.parametrize("dump,load", [(pickle.dumps, pickle.loads), (cloudpickle.dumps, cloudpickle.loads),
                                       (copy.deepcopy, lambda x: x)])
@pytest.mark.parametrize("control", ["mode", "torque"])
def test_envs_pickle_and_copy_and_continue_bit_for_bit(dump, load, control):
    """Every id (the obstacle ids too), both controls."""
    for env_id in ENV_IDS + lm_envs.OBSTACLE_ENV_IDS:
        env = gym.make(env_id, control=control)
        env.reset(seed=4)
        rng = np.random.default_rng(1)
        for _ in range(25):
            env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
        twin = load(dump(env))
        actions = [rng.uniform(-1, 1, env.action_space.shape).astype(np.float32) for _ in range(30)]
        for a in actions:
            r1, r2 = env.step(a), twin.step(a)
            assert np.array_equal(r1[0], r2[0]) and r1[1:4] == r2[1:4]
        # the RNG travels too: unseeded resets draw the same next task
        assert np.array_equal(env.reset()[0], twin.reset()[0])
    fresh = load(dump(gym.make("LMRobot-R1-v0")))        # never reset: copies too
    assert fresh.reset(seed=0)[0].shape == gym.make("LMRobot-R1-v0").reset(seed=0)[0].shape


def test_state_without_physics_is_rebuilt_from_named_fields():
    env = gym.make("LMRobot-R1-v0").unwrapped
    env.reset(seed=0)
    st = env.get_state()
    st["xi"] += 0.1
    with pytest.raises(ValueError, match="disagrees with state\\['physics'\\]"):
        env.set_state(st)
    st.pop("physics")
    env.set_state(st)
    assert env.get_state()["xi"] == st["xi"]


def _bad_states(env):
    st = env.get_state()
    cases = {
        "state['goal']['xi']": dict(st, goal={"xi": float("nan")}),
        "state['theta1']": dict(st, theta1=float("inf")),
        "state['theta1_dot']": dict(st, theta1_dot=float("nan")),
        "state['brake_anchors']['xi']": dict(st, brake_anchors={"xi": float("nan")}),
        "state['xi']": dict(st, xi="1.0"),
        "state['elapsed_steps']": dict(st, elapsed_steps="x"),
        "state['phase']": dict(st, phase="FLYING"),
        "mode": dict(st, mode="MANIPULATION"),
        "state['physics']['bodies']['link1']": dict(st, physics=dict(
            st["physics"], bodies=dict(st["physics"]["bodies"], link1=(math.nan,) * 9))),
        "unknown field": dict(st, colour=3),
    }
    named = {k: v for k, v in st.items() if k != "physics"}
    model = env.unwrapped.model
    cases["below its surface"] = dict(named, theta2=model.theta2_at_height(named["theta1"], -0.05))
    return cases


def test_bad_states_raise_before_anything_changes():
    env = gym.make("LMRobot-R1-v0").unwrapped
    env.reset(seed=2)
    env.action_space.seed(2)
    for _ in range(5):
        env.step(env.action_space.sample())
    before = env.get_state()
    scene = env._scene
    for match, bad in _bad_states(env).items():
        with pytest.raises(ValueError, match=re.escape(match)):
            env.set_state(bad)
        assert env._scene is scene and env.get_state() == before


def test_set_state_accepts_mode_names_ints_and_modes():
    env = gym.make("LMRobot-R3-v0").unwrapped
    env.reset(seed=0)
    st = env.get_state()
    st.pop("physics")
    for mode in ("LOCOMOTION", "loco_manip", Mode.MANIPULATION, 1):
        env.set_state(dict(st, mode=mode))
        assert env.get_state()["mode"] == env.model.check_mode(mode)
    with pytest.raises(ValueError, match="valid: \\['FREE', 'LOCOMOTION', 'MANIPULATION', 'LOCO_MANIP'\\]"):
        env.set_state(dict(st, mode="WALK"))


@pytest.mark.parametrize("start,match", [
    ({"xi": 100.0, "alpha": 0.0, "theta1": 1.0}, "beside the platform"),
    ({"xi": 1e5, "alpha": 1e5, "theta1": 1.0}, "off its rail"),
    ({"xi": 0.0, "alpha": 0.0, "theta1": 1.5}, "fold band"),
    ({"xi": 0.0, "alpha": 0.0, "theta1": 0.1}, "edge guard"),
])
def test_bad_starts_raise(start, match):
    env = gym.make("LMRobot-R3-v0")
    with pytest.raises(ValueError, match=match):
        env.reset(seed=0, options={"start": start})


def test_every_valid_start_is_pressed_on_its_surface_at_rest():
    """At the largest valid start_range and a user start at the edge of its range
    the foot is on its surface (contact, stratum S1) and every slider at rest."""
    for env_id, rng_max in (("LMRobot-R1-v0", 9990.0), ("LMRobot-R2-v0", 26.0), ("LMRobot-R3-v0", 12.0)):
        env = gym.make(env_id, start_range=rng_max)
        sliders = env.unwrapped.sliders
        for seed in range(40):
            obs, info = env.reset(seed=seed)
            d = lm_envs.decode_observation(env_id, obs)
            assert info["contact"] and info["stratum"] == "S1", (env_id, seed)
            assert all(abs(d[s + "_dot"]) < 1e-6 for s in sliders)
        (a, b), (c, dd) = env.unwrapped.model.contact_theta1_intervals()
        for th1 in (a, b, c, dd):
            _, info = env.reset(seed=0, options={"start": {"theta1": th1}})
            assert info["contact"]
    with pytest.raises(ValueError, match="start_range"):
        gym.make("LMRobot-R3-v0", start_range=20)
    with pytest.raises(ValueError, match="theta1_range"):
        gym.make("LMRobot-R1-v0", theta1_range=(1.45, 1.65))       # inside the fold band only


@pytest.mark.parametrize("params,match", [
    ({"l": 0.12}, "fold_guard"),
    ({"stabiliser": "no"}, "stabiliser"),
    ({"physics_hz": 240.0}, "positive int"),
    ({"mu": True}, "finite number"),
    ({"clearance": 0.7}, "clearance"),
    ({"platform_length": 3.0}, "platform_length"),
    ({"edge_guard": 1.6}, "edge_guard"),
])
def test_inconsistent_params_raise_at_make(params, match):
    with pytest.raises(ValueError, match=match):
        gym.make("LMRobot-R1-v0", params=params)


def test_scaled_robot_runs():
    """A robot scaled down with its guards is valid and steps without errors."""
    env = gym.make("LMRobot-R3-v0", params={"l": 0.12, "fold_guard": 0.036, "clearance": 0.005,
                                            "foot_radius": 0.002}, start_range=0.1, goal_range=(0.01, 0.1))
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs))
