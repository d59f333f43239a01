"""Wrappers that the registrations apply (``gym.make`` puts them outermost)."""
from __future__ import annotations

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs


class GoalEnvAPI(gym.Wrapper, RecordConstructorArgs):
    """Expose a goal-format env's ``compute_reward`` at the top of the wrapper stack.

    Gymnasium 1.x wrappers no longer forward attributes, so after ``gym.make`` the
    ``compute_reward`` of ``obs_format="goal"`` sat below TimeLimit, where SB3's
    ``check_env`` (which calls ``env.compute_reward``) could not see it. With
    ``obs_format="flat"`` this wrapper adds nothing (no ``compute_reward``: SB3 must
    not take a flat env for a goal env).
    """

    def __init__(self, env: gym.Env):
        RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        reward = getattr(env.unwrapped, "compute_reward", None)
        if reward is not None:
            self.compute_reward = reward
