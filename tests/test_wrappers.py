"""The agents' action/observation parametrisation (agents.wrappers)."""
import gymnasium as gym
import numpy as np
import pytest

import lm_envs  # noqa: F401
from agents.wrappers import ContactCommand, RelativeObservation
from baselines import make_oracle
from lm_envs.observation import obs_fields
from lm_envs.robot import Mode

ENV_IDS = ["LMRobot-R1-v0", "LMRobot-R2-v0", "LMRobot-R3-v0"]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_oracle_through_the_agent_parametrisation_still_succeeds(env_id):
    """agent_action inverts env_action: the oracle's actions, mapped into the agent's
    space and back, reproduce its mode choices and solve the same tasks."""
    env = ContactCommand(gym.make(env_id, max_episode_steps=1500))
    oracle = make_oracle(env_id, "stroke")
    k = len(env.modes)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        oracle.reset()
        while True:
            expert, _ = oracle.predict(obs, deterministic=True)
            agent = env.agent_action(obs, expert)
            back = env.env_action(obs, agent)
            assert np.array_equal(back[:k], expert[:k])
            if np.argmax(expert[:k]) != 0:     # contact command: same joint rate unless clipped
                assert abs(agent[k]) < 1.0 and back[k] == pytest.approx(expert[k], abs=1e-5)
            obs, _, term, trunc, _ = env.step(agent)
            if term or trunc:
                break
        assert term, f"{env_id} task {seed} failed through the agent parametrisation"


def test_contact_command_is_a_leaf_speed():
    """A contact command of c drives d(delta)/dt to c * contact_speed, whatever theta1."""
    for th1 in (0.7, 1.1, 2.3):
        env = ContactCommand(gym.make("LMRobot-R1-v0"), contact_speed=0.5)
        env.reset(seed=0, options={"start": {"xi": 0.0, "theta1": th1}, "goal": {"xi": 1.5}})
        c = 0.2 if th1 < 1.5708 else -0.2    # head away from the fold
        speeds = []
        for _ in range(12):
            obs, _, _, _, info = env.step(np.array([-1.0, 1.0, c, 0.0]))
            speeds.append(obs[obs_fields("R1").index("xi_dot")])
        assert info["mode"] == Mode.LOCOMOTION and info["slip"] < 1e-3
        assert np.mean(speeds[-4:]) == pytest.approx(0.1 * np.sign(c), rel=0.1)


def test_mode_hysteresis():
    env = ContactCommand(gym.make("LMRobot-R1-v0"), hysteresis=0.5)
    env.reset(seed=0)                                   # starts in LOCOMOTION, foot down
    _, _, _, _, info = env.step(np.array([0.3, 0.0, 0.0, 0.0]))
    assert info["mode"] == Mode.LOCOMOTION              # FREE leads by 0.3 < 0.5: no switch
    _, _, _, _, info = env.step(np.array([0.6, 0.0, 0.0, 0.0]))
    assert info["mode"] == Mode.FREE                    # leads by 0.6: switch
    _, _, _, _, info = env.step(np.array([0.0, 0.4, 0.0, 0.0]))
    assert info["mode"] == Mode.FREE
    plain = ContactCommand(gym.make("LMRobot-R1-v0"), hysteresis=0.0)
    plain.reset(seed=0)
    assert plain.step(np.array([0.01, 0.0, 0.0, 0.0]))[4]["mode"] == Mode.FREE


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
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, 1.0, np.nan, 0.0]))
    with pytest.raises(ValueError, match="4 finite"):
        env.step(np.zeros(3))
