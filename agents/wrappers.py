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
      ``docs/experiments.md``): the braking command of the last 5 cm was 2-6 %
      of the action range, below PPO's exploration noise. FREE commands (joint rates)
      become one command too: u in [-1, 1] is theta1_dot = u * u_max, and theta2 is
      servoed to keep the foot at the FREE clearance height (as the oracles' FREE
      legs do), so a swing back for the next stroke is one number, not two joint
      rates of which most combinations lift the foot high (and a high foot takes
      seconds to touch down again).
    So the agent's action is (one score per mode, u): one dimension fewer than the env's.
    * Mode hysteresis: the agent's mode scores switch away from the current mode
      only when another score beats the current mode's score by ``hysteresis``. A
      plain argmax of noisy scores flips between FREE and touch-down every few steps
      (each flip is a lift-off or touch-down of ~0.1-0.3 s).
    Both read theta1 and the current mode from the last flat observation, so the
    agent stays a function of the observation (no hidden state).

:class:`MirrorSymmetry` (observation and action)
    The robots are symmetric under the reflection x -> -x of the plane: sliders,
    goals, errors and velocities change sign, theta1 -> pi - theta1, theta2 -> -theta2,
    and every command (a leaf speed, a joint rate) changes sign. The wrapper shows the
    agent each state in the half where the summed slider error is >= 0 (mirroring the
    others) and mirrors the agent's command back, so one policy serves both travel
    directions. Without it, scratch PPO on R2 learned one direction only (0 % of the
    tasks with a negative error, 13 % of the positive ones; 2M steps, seed 0).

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

from lm_envs.actions import clearance_rate, encode_mode_action, joint_command_indices
from lm_envs.observation import obs_fields, state_fields
from lm_envs.robot import Mode



def _lm_env(env: gym.Env, who: str, reads_flat_obs: bool = False, goal_ok: bool = False,
            controls: tuple[str, ...] = ("mode",)):
    """The LMRobot env under ``env`` (one of ``controls``, flat observation, or with
    ``goal_ok`` also the goal format); with ``reads_flat_obs`` also check that no
    observation wrapper sits in between."""
    base = env.unwrapped
    model = getattr(base, "model", None)
    if model is None or not hasattr(base, "modes"):
        raise ValueError(f"{who} wraps an LMRobot env, got {type(base).__name__}")
    formats = ("flat", "goal") if goal_ok else ("flat",)
    if getattr(base, "control", None) not in controls or getattr(base, "obs_format", None) not in formats:
        want = f"control={controls[0]!r}" if len(controls) == 1 else f"control in {list(controls)}"
        raise ValueError(f"{who} needs {want} and obs_format in {list(formats)}, got control="
                         f"{getattr(base, 'control', None)!r}, obs_format={getattr(base, 'obs_format', None)!r}")
    if reads_flat_obs and env.observation_space != base.observation_space:
        raise ValueError(f"{who} reads the env's own observation: list it before (inside) "
                         "any observation wrapper such as RelativeObservation")
    return base


def _state_part(obs: Any) -> np.ndarray:
    """The state fields of a flat observation, or of a goal-format one's ``observation``."""
    return np.asarray(obs["observation"] if isinstance(obs, dict) else obs, dtype=np.float64)


class ContactCommand(gym.Wrapper):
    """Agent action -> env contact-mode action (leaf-speed command, mode hysteresis).

    Args:
        contact_speed: leaf speed |d(delta)/dt| [m/s] of a contact command of 1.
        hysteresis: score margin another mode needs over the current mode to be chosen.

    The action space is Box(-1, 1, (modes + 1,)): one score per mode, then u (a leaf
    speed in contact modes, theta1_dot in FREE). :meth:`agent_action` maps an env
    action (e.g. an oracle's) back into it, for behaviour cloning in the agent's
    parametrisation.
    """

    def __init__(self, env: gym.Env, contact_speed: float = 0.5, hysteresis: float = 0.5):
        super().__init__(env)
        base = _lm_env(env, "ContactCommand", reads_flat_obs=True, goal_ok=True)
        if not (isinstance(contact_speed, (int, float)) and math.isfinite(contact_speed) and contact_speed > 0):
            raise ValueError(f"contact_speed must be a finite speed > 0 [m/s], got {contact_speed!r}")
        if not (isinstance(hysteresis, (int, float)) and 0.0 <= hysteresis < 2.0):
            raise ValueError(f"hysteresis must be a score margin in [0, 2), got {hysteresis!r}")
        self.model = base.model
        self.modes = tuple(base.modes)
        self.contact_speed = float(contact_speed)
        self.hysteresis = float(hysteresis)
        fields = state_fields if base.obs_format == "goal" else obs_fields   # the goal format: its observation part
        names = fields(self.model.name, base.has_obstacles)
        self._i_theta1 = names.index("theta1")
        self._i_theta2 = names.index("theta2")
        self.action_space = spaces.Box(-1.0, 1.0, shape=(len(self.modes) + 1,), dtype=np.float32)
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
        """The env action for agent ``action`` taken at the env's observation ``obs``."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        k = len(self.modes)
        if a.shape != (k + 1,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be {k + 1} finite numbers (mode scores {[m.name for m in self.modes]}, "
                             f"then u), got {action!r}")
        o = _state_part(obs)
        cur = self._current_mode(o)
        best = int(np.argmax(a[:k]))
        if best != cur and a[best] < a[cur] + self.hysteresis:
            best = cur
        mode = self.modes[best]
        u = float(np.clip(a[k], -1.0, 1.0))
        th1 = float(o[self._i_theta1])
        if mode == Mode.FREE:
            u1 = u * self._u_max
            cmd = (u1, clearance_rate(self.model, th1, float(o[self._i_theta2]), u1))
        else:
            cmd = (u * self.contact_speed / self.model.leaf_rate(th1), 0.0)
        return encode_mode_action(self.model, mode, cmd, out=self._out).copy()

    def agent_action(self, obs: Any, env_action: Any) -> np.ndarray:
        """Inverse of :meth:`env_action` for an env action with one-hot mode scores
        (e.g. an oracle's): the agent action with the same mode and the same theta1
        command (contact commands beyond ``contact_speed`` are clipped; a FREE u2 is
        replaced by the clearance servo)."""
        e = np.asarray(env_action, dtype=np.float64).reshape(-1)
        k = len(self.modes)
        out = np.empty(k + 1, dtype=np.float32)
        out[:k] = e[:k]
        mode = self.modes[int(np.argmax(e[:k]))]
        if mode == Mode.FREE:
            out[k] = e[k]
        else:
            th1 = float(_state_part(obs)[self._i_theta1])
            out[k] = np.clip(e[k] * self._u_max * self.model.leaf_rate(th1) / self.contact_speed, -1.0, 1.0)
        return out


class MirrorSymmetry(gym.Wrapper):
    """Show every state with summed slider error >= 0; mirror the others (x -> -x).

    List it after (outside) :class:`ContactCommand` and before (inside) observation
    wrappers such as :class:`RelativeObservation`: it reads the env's flat
    observation. The reflection is exact for the model and the controller (the leaf
    rate 2 l sin(theta1) + r, the fold band and the edge guards are all symmetric
    about theta1 = pi/2; test ``test_mirror_is_a_symmetry_of_the_physics``).
    Mode scores pass through; the command(s) change sign. In torque control the
    joint torques change sign (theta1 -> pi - theta1, theta2 -> -theta2) and R3's
    brake scores pass through.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        base = _lm_env(env, "MirrorSymmetry", reads_flat_obs=True, controls=("mode", "torque"))
        names = obs_fields(base.model.name, base.has_obstacles)
        n_act = int(np.prod(env.action_space.shape))
        if base.control == "torque":
            self._cmd = joint_command_indices(base.model, "torque")   # tau1, tau2: they change sign
        else:
            k = len(base.modes)
            if n_act not in (k + 1, k + 2):
                raise ValueError(f"MirrorSymmetry expects a contact-mode action (mode scores, then commands), "
                                 f"got action shape {env.action_space.shape}")
            self._cmd = np.arange(k, n_act)                  # the command entries: they change sign
        sliders = base.sliders
        neg = [s for s in sliders] + [s + "_dot" for s in sliders] + ["theta2", "theta1_dot", "theta2_dot"]
        neg += [s + "_goal" for s in sliders] + [s + "_error" for s in sliders]
        neg += [n for n in names if n.startswith("obstacle") and n.endswith("_dx")]   # x - xi of each circle
        self._sign = np.ones(len(names), dtype=np.float32)
        self._sign[[names.index(n) for n in neg]] = -1.0
        self._i_theta1 = names.index("theta1")
        self._i_theta2 = names.index("theta2")
        self._errors = np.array([names.index(s + "_error") for s in sliders])
        self._obs: np.ndarray | None = None

    def mirrored(self, obs: Any) -> bool:
        """Whether flat observation ``obs`` is shown mirrored (summed slider error < 0)."""
        return float(np.sum(np.asarray(obs, dtype=np.float64)[self._errors])) < 0.0

    def observation(self, obs: Any) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        if not self.mirrored(o):
            return o.copy()
        out = o * self._sign
        out[self._i_theta1] = np.float32(math.pi) - o[self._i_theta1]
        if out[self._i_theta1] > math.pi:                    # keep theta1 in (-pi, pi] (an arm turned over
            out[self._i_theta1] -= np.float32(2.0 * math.pi)  # by torques; in contact it stays in (0, pi))
        if out[self._i_theta2] <= -math.pi:                  # keep theta2 in (-pi, pi]
            out[self._i_theta2] = np.float32(math.pi)
        return out

    def _flip(self, obs: Any, action: Any) -> np.ndarray:
        a = np.array(action, dtype=np.float32).reshape(-1)
        if self.mirrored(obs):
            a[self._cmd] = -a[self._cmd]
        return a

    def env_action(self, obs: Any, action: Any) -> np.ndarray:
        """The inner env's action for agent ``action`` at inner (flat) observation ``obs``."""
        return self._flip(obs, action)

    def agent_action(self, obs: Any, inner_action: Any) -> np.ndarray:
        """Inverse of :meth:`env_action` (the reflection is its own inverse)."""
        return self._flip(obs, inner_action)

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return self.observation(obs), info

    def step(self, action: Any):
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        obs, reward, term, trunc, info = self.env.step(self.env_action(self._obs, action))
        self._obs = obs
        return self.observation(obs), reward, term, trunc, info


class RelativeObservation(gym.ObservationWrapper):
    """Flat observation without the absolute slider positions and goals (errors kept).

    Args:
        fine_scale: if given [m], also ``<slider>_error_fine`` = tanh(error / fine_scale)
            per slider: the errors at the scale of the last centimetres. Normalised by
            their spread over a task (~1 m), the decisions an expert takes at 1-2 cm
            (stop, switch segment) are 0.02 standard deviations apart; this channel
            puts them ~0.3 apart.
        stroke_room: if given [m], also ``fold_room`` and ``edge_room`` =
            tanh(room / stroke_room): the leaf travel (change of delta along S1,
            :meth:`RobotModel.delta_change`) left from theta1 to the fold guard and to
            the edge guard of theta1's side (0 at or past a guard). A stroke that
            has run into a guard stops with every other input unchanged; this channel
            says so (R3's mean-action fixed points, ``docs/experiments.md``).
    """

    def __init__(self, env: gym.Env, fine_scale: float | None = None, stroke_room: float | None = None):
        super().__init__(env)
        base = _lm_env(env, "RelativeObservation", controls=("mode", "torque"))
        for name, v in (("fine_scale", fine_scale), ("stroke_room", stroke_room)):
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a length > 0 [m] or None, got {v!r}")
        names = obs_fields(base.model.name, base.has_obstacles)
        drop = set(base.sliders) | {s + "_goal" for s in base.sliders}
        kept = tuple(n for n in names if n not in drop)
        self._keep = np.array([names.index(n) for n in kept])
        self.model = base.model
        self.fine_scale = None if fine_scale is None else float(fine_scale)
        self.stroke_room = None if stroke_room is None else float(stroke_room)
        self._errors = np.array([names.index(s + "_error") for s in base.sliders])
        self._i_theta1 = names.index("theta1")
        fine = tuple(s + "_error_fine" for s in base.sliders) if fine_scale is not None else ()
        room = ("fold_room", "edge_room") if stroke_room is not None else ()
        self.fields = kept + fine + room
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self.fields),), dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        parts = [obs[..., self._keep]]
        if self.fine_scale is not None:
            parts.append(np.tanh(obs[..., self._errors] / np.float32(self.fine_scale)).astype(np.float32))
        if self.stroke_room is not None:
            th1 = np.asarray(obs[..., self._i_theta1], dtype=np.float64)
            room = np.array([self.rooms(float(t)) for t in th1.reshape(-1)]).reshape(th1.shape + (2,))
            parts.append(np.tanh(room / self.stroke_room).astype(np.float32))
        return parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)

    def rooms(self, th1: float) -> tuple[float, float]:
        """(to the fold guard, to the edge guard) [m]: the leaf travel left from theta1
        to the guards of its side's contact interval, 0 at or past a guard."""
        m = self.model
        ahead, behind = m.contact_theta1_intervals()
        if th1 < 0.5 * math.pi:
            edge, fold = ahead
            past_fold, past_edge = th1 >= fold, th1 <= edge
        else:
            fold, edge = behind
            past_fold, past_edge = th1 <= fold, th1 >= edge
        return (0.0 if past_fold else abs(m.delta_change(th1, fold)),
                0.0 if past_edge else abs(m.delta_change(th1, edge)))


class FlattenGoal(gym.ObservationWrapper):
    """A goal-format observation as one flat vector: its entries concatenated in the
    order of the Dict space's keys (``achieved_goal``, ``desired_goal``,
    ``observation``), the order in which SB3's ``CombinedExtractor`` feeds a
    ``MultiInputPolicy``. A saved agent of an HER run (SAC / TD3 on
    ``obs_format="goal"``) lists it last: its actor is stored as the equivalent MLP on
    this vector, so it loads and evaluates like every flat agent."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, spaces.Dict) or not all(isinstance(s, spaces.Box) and len(s.shape) == 1
                                                         for s in space.spaces.values()):
            raise ValueError(f"FlattenGoal needs a Dict of flat Box observations (obs_format='goal'), got {space}")
        self.keys = tuple(space.spaces)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(sum(s.shape[0] for s in space.spaces.values()),),
                                            dtype=np.float32)

    def observation(self, observation: Any) -> np.ndarray:
        return np.concatenate([np.asarray(observation[k], dtype=np.float32) for k in self.keys], axis=-1)


def _is_action_layer(layer: Any) -> bool:
    """A wrapper that maps the agent's action at its inner observation (``env_action``,
    ``agent_action(obs, inner_action)``): ContactCommand, MirrorSymmetry."""
    cls = type(layer)                    # the class, not the instance: no wrapper attribute forwarding
    return callable(getattr(cls, "env_action", None)) and callable(getattr(cls, "agent_action", None))


def _is_observation_layer(layer: Any) -> bool:
    """A wrapper whose ``observation(obs)`` is what it shows outward: any
    gym.ObservationWrapper, and MirrorSymmetry."""
    return isinstance(layer, gym.ObservationWrapper) or isinstance(layer, MirrorSymmetry)


class AgentInterface:
    """An ``env_wrapper`` stack as functions of the raw flat observation.

    Behaviour cloning needs the agent's view of states and actions that were not
    produced through the wrappers: oracle labels are env actions taken at raw
    observations. ``observation`` maps a raw observation to what the agent sees,
    ``env_action`` an agent action to the env action the wrappers would send, and
    ``agent_action`` an env action (with one-hot mode scores) back into the agent's
    space. Each wrapper must be an action layer (``env_action``/``agent_action`` of
    its inner observation: :class:`ContactCommand`, :class:`MirrorSymmetry`), an
    observation layer (any ``gym.ObservationWrapper``, :class:`MirrorSymmetry`), or both.
    ``env_kwargs`` are the ``gym.make`` keyword arguments of the agent's env (e.g.
    ``{"control": "torque"}``; an empty ``env_wrapper`` is the raw env's own view).
    """

    def __init__(self, env_id: str, env_wrapper: list | None, env_kwargs: dict | None = None):
        self.spec = list(env_wrapper or [])
        raw = gym.make(env_id, **(env_kwargs or {}))
        env = wrapper_fn(self.spec)(raw) if self.spec else raw
        self.observation_space, self.action_space = env.observation_space, env.action_space
        layers = []
        e = env
        while e is not raw:
            if not (_is_action_layer(e) or _is_observation_layer(e)):
                raise ValueError(f"AgentInterface supports ContactCommand, MirrorSymmetry and observation "
                                 f"wrappers, not {type(e).__name__} (in env_wrapper {self.spec})")
            layers.append(e)
            e = e.env
        self.layers = layers[::-1]           # innermost first

    def _obs_per_layer(self, raw_obs: Any) -> list:
        """obs[i]: the observation layer i receives from inside (obs[-1]: the agent's)."""
        out = [np.asarray(raw_obs, dtype=np.float32)]
        for layer in self.layers:
            o = out[-1]
            out.append(layer.observation(o) if _is_observation_layer(layer) else o)
        return out

    def observation(self, raw_obs: Any) -> np.ndarray:
        return self._obs_per_layer(raw_obs)[-1]

    def env_action(self, raw_obs: Any, agent_action: Any) -> np.ndarray:
        obs = self._obs_per_layer(raw_obs)
        a = np.asarray(agent_action, dtype=np.float32)
        for i in reversed(range(len(self.layers))):
            if _is_action_layer(self.layers[i]):
                a = self.layers[i].env_action(obs[i], a)
        return a

    def agent_action(self, raw_obs: Any, env_action: Any) -> np.ndarray:
        obs = self._obs_per_layer(raw_obs)
        a = np.asarray(env_action, dtype=np.float32)
        for i, layer in enumerate(self.layers):
            if _is_action_layer(layer):
                a = layer.agent_action(obs[i], a)
        return a

    def pairs(self, raw_obs: np.ndarray, env_actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(agent observations, agent actions) of raw (observation, env action) pairs."""
        o = [self.observation(x) for x in raw_obs]
        a = [self.agent_action(x, y) for x, y in zip(raw_obs, env_actions)]
        return np.asarray(o, dtype=np.float64), np.asarray(a, dtype=np.float32)


def wrapper_classes() -> dict[str, type]:
    """The env wrappers an env_wrapper list (conf file, agent.json) may name: this
    project's agent interface, nothing else (a name is never imported)."""
    return {f"agents.wrappers.{c.__name__}": c for c in (ContactCommand, MirrorSymmetry, RelativeObservation,
                                                         FlattenGoal)}


def wrapper_fn(spec: list) -> Any:
    """Build the zoo's env_wrapper list ([{'module.Class': kwargs}, ...]) as one callable
    (names from :func:`wrapper_classes`)."""
    from agents.zoo import check_zoo_list

    allowed = wrapper_classes()
    wrappers = [(allowed[name], kwargs) for name, kwargs in check_zoo_list(spec, allowed, "env_wrapper")]

    def wrap(env: gym.Env) -> gym.Env:
        for cls, kwargs in wrappers:
            env = cls(env, **kwargs)
        return env
    return wrap
