"""Wrappers that the registrations apply (``gym.make`` puts them outermost)."""
from __future__ import annotations

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs


class GoalEnvAPI(gym.Wrapper, RecordConstructorArgs):
    """Expose a goal-format env's ``compute_reward`` at the top of the wrapper stack.

    Gymnasium 1.x wrappers no longer forward attributes, so after ``gym.make`` the
    ``compute_reward`` of ``obs_format="goal"`` sits below TimeLimit, where SB3's
    ``check_env`` (which calls ``env.compute_reward``) cannot see it:
    ``check_env(GoalEnvAPI(gym.make(id, obs_format="goal")))``. (HER reaches it
    through ``get_wrapper_attr``; the registrations do not add this wrapper, since
    ``gym.make_vec`` refuses a native batch for ids with extra wrappers.) With
    ``obs_format="flat"`` this wrapper adds nothing (no ``compute_reward``: SB3 must
    not take a flat env for a goal env).
    """

    def __init__(self, env: gym.Env):
        RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        reward = getattr(env.unwrapped, "compute_reward", None)
        if reward is not None:
            self.compute_reward = reward
