"""The learned agents' side of the action and observation interface.

Two Gymnasium wrappers, listed as the zoo's ``env_wrapper`` in
``agents/hyperparams/ppo.yml`` (so ``rl_zoo3.train`` and ``scripts/train_ppo.py``
build the same agent) and re-applied by ``scripts/evaluate.py`` from the run's
``agent.json``. They change how the agent *parametrises* its commands, not what
reaches the robot: every env step still receives an ordinary contact-mode action
of :meth:`LMRobotEnv.encode_action`, the same interface the oracles use, and the
episodes, rewards and metrics are the env's own.

:class:`ContactCommand` (action)
    * Contact-mode command as a leaf speed. In a contact mode the agent's u1 in
      [-1, 1] asks for d(delta)/dt = u1 * ``contact_speed`` [m/s] and is turned into
      the joint rate theta1_dot = d(delta)/dt / leaf_rate(theta1). The env's own
      scale, u1 * u_max [rad/s], is a leaf speed of up to 2 l sin(theta1) u_max = 4 m/s
      while friction brakes the slider at only 0.1-0.6 m/s² (R3 0.025-0.15 m/s²,
      ``scripts/bc_diagnostics.py``): the braking command of the last 5 cm was 2-6 %
      of the action range, below PPO's exploration noise. FREE commands (joint rates)
      are passed on unchanged.
    * Mode hysteresis: the agent's mode scores switch away from the current mode
      only when another score beats the current mode's score by ``hysteresis``. A
      plain argmax of noisy scores flips between FREE and touch-down every few steps
      (each flip is a lift-off or touch-down of ~0.1-0.3 s).
    Both read theta1 and the current mode from the last flat observation, so the
    agent stays a function of the observation (no hidden state).

:class:`RelativeObservation` (observation)
    Drops the absolute slider positions and goals and keeps the errors
    (goal - position): the dynamics do not depend on where along the ground or the
    60 m platform the robot is, so the absolute values only add input a policy has
    to learn to ignore.
"""
from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lm_envs.actions import encode_mode_action
from lm_envs.observation import obs_fields
from lm_envs.robot import Mode


def _lm_env(env: gym.Env, who: str):
    base = env.unwrapped
    model = getattr(base, "model", None)
    if model is None or not hasattr(base, "modes"):
        raise ValueError(f"{who} wraps an LMRobot env, got {type(base).__name__}")
    if getattr(base, "control", None) != "mode" or getattr(base, "obs_format", None) != "flat":
        raise ValueError(f"{who} needs control='mode' and obs_format='flat', got control="
                         f"{getattr(base, 'control', None)!r}, obs_format={getattr(base, 'obs_format', None)!r}")
    return base


class ContactCommand(gym.Wrapper):
    """Agent action -> env contact-mode action (leaf-speed command, mode hysteresis).

    Args:
        contact_speed: leaf speed |d(delta)/dt| [m/s] of a contact command of 1.
        hysteresis: score margin another mode needs over the current mode to be chosen.

    The action space keeps the env's layout (one score per mode, then u1, u2) and
    bounds [-1, 1]; :meth:`agent_action` maps an env action (e.g. an oracle's) back
    into it, for behaviour cloning in the agent's parametrisation.
    """

    def __init__(self, env: gym.Env, contact_speed: float = 0.5, hysteresis: float = 0.5):
        super().__init__(env)
        base = _lm_env(env, "ContactCommand")
        if not (isinstance(contact_speed, (int, float)) and math.isfinite(contact_speed) and contact_speed > 0):
            raise ValueError(f"contact_speed must be a finite speed > 0 [m/s], got {contact_speed!r}")
        if not (isinstance(hysteresis, (int, float)) and 0.0 <= hysteresis < 2.0):
            raise ValueError(f"hysteresis must be a score margin in [0, 2), got {hysteresis!r}")
        if env.observation_space.shape != base.observation_space.shape:
            raise ValueError("ContactCommand reads the env's flat observation: list it before (inside) "
                             "any observation wrapper such as RelativeObservation")
        self.model = base.model
        self.modes = tuple(base.modes)
        self.contact_speed = float(contact_speed)
        self.hysteresis = float(hysteresis)
        names = obs_fields(self.model.name)
        self._i_theta1 = names.index("theta1")
        self._i_mode = [names.index("mode_" + m.name) for m in self.modes]
        self._u_max = self.model.params.u_max
        self._obs: np.ndarray | None = None
        self._out = np.empty(env.action_space.shape, dtype=np.float32)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action: Any):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, term, trunc, info = self.env.step(self.env_action(self._obs, action))
        self._obs = obs
        return obs, reward, term, trunc, info

    # ------------------------------------------------------------ the mapping
    def _current_mode(self, obs: np.ndarray) -> int:
        return int(np.argmax([obs[i] for i in self._i_mode]))

    def env_action(self, obs: Any, action: Any) -> np.ndarray:
        """The env action for agent ``action`` taken at flat observation ``obs``."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        k = len(self.modes)
        if a.shape != (k + 2,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be {k + 2} finite numbers (mode scores {[m.name for m in self.modes]}, "
                             f"u1, u2), got {action!r}")
        o = np.asarray(obs, dtype=np.float64)
        cur = self._current_mode(o)
        best = int(np.argmax(a[:k]))
        if best != cur and a[best] < a[cur] + self.hysteresis:
            best = cur
        mode = self.modes[best]
        u1, u2 = float(np.clip(a[k], -1, 1)), float(np.clip(a[k + 1], -1, 1))
        if mode == Mode.FREE:
            u = (u1 * self._u_max, u2 * self._u_max)
        else:
            u = (u1 * self.contact_speed / self.model.leaf_rate(float(o[self._i_theta1])), 0.0)
        return encode_mode_action(self.model, mode, u, out=self._out).copy()

    def agent_action(self, obs: Any, env_action: Any) -> np.ndarray:
        """Inverse of :meth:`env_action` for an env action with one-hot mode scores
        (e.g. an oracle's): the agent action that produces the same env action
        (contact commands beyond ``contact_speed`` are clipped)."""
        e = np.asarray(env_action, dtype=np.float64).reshape(-1)
        k = len(self.modes)
        out = e.astype(np.float32).copy()
        mode = self.modes[int(np.argmax(e[:k]))]
        if mode != Mode.FREE:
            o = np.asarray(obs, dtype=np.float64)
            speed = e[k] * self._u_max * self.model.leaf_rate(float(o[self._i_theta1]))
            out[k] = np.clip(speed / self.contact_speed, -1.0, 1.0)
            out[k + 1] = 0.0
        return out


class RelativeObservation(gym.ObservationWrapper):
    """Flat observation without the absolute slider positions and goals (errors kept)."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        base = _lm_env(env, "RelativeObservation")
        names = obs_fields(base.model.name)
        drop = set(base.sliders) | {s + "_goal" for s in base.sliders}
        self.fields = tuple(n for n in names if n not in drop)
        self._keep = np.array([names.index(n) for n in self.fields])
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self._keep),), dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return np.asarray(observation, dtype=np.float32)[..., self._keep]
