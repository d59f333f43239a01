"""Observation layouts and :func:`decode_observation`.

The flat observation (``obs_format="flat"``) is a float32 vector holding the
full state, so a policy needs nothing else. Fields, in order, by robot:

* R1: xi, xi_dot, theta1, theta2, theta1_dot, theta2_dot, foot_height, contact,
  mode_FREE, mode_LOCOMOTION, xi_goal, xi_error
* R2: alpha, alpha_dot, theta1, ..., contact, mode_FREE, mode_MANIPULATION,
  alpha_goal, alpha_error
* R3: xi, alpha, xi_dot, alpha_dot, theta1, ..., contact, mode_FREE,
  mode_LOCOMOTION, mode_MANIPULATION, mode_LOCO_MANIP, xi_goal, alpha_goal,
  xi_error, alpha_error

Angles are wrapped to (-pi, pi] [rad]; positions [m]; velocities [m/s, rad/s];
``foot_height`` is the foot-centre height above the contact line [m] (0 on S1);
``contact`` is 1.0 when Pymunk reports a foot contact; the ``mode_*`` entries are
a one-hot of the current mode; ``*_error`` = goal - position.

In ``obs_format="goal"`` the Dict holds ``observation`` (the flat fields without
the goal and error entries), ``achieved_goal`` (slider positions) and
``desired_goal`` (goal positions).

Envs with obstacles (the ``-Obstacles-v0`` ids, or any ``obstacles`` kwarg) append
``MAX_OBSTACLES`` = 3 slots to the flat vector and to ``observation``:
``obstacle{i}_dx`` (circle x minus the shoulder's xi), ``obstacle{i}_y``,
``obstacle{i}_r`` [m] and ``obstacle{i}_present`` (1.0, or 0.0 with zeros in an
unused slot).
"""
from __future__ import annotations

from typing import Any

import numpy as np

from lm_envs.obstacles import obstacle_field_names
from lm_envs.robot import ROBOT_MODES, ROBOT_NAMES, ROBOT_SLIDERS, RobotModel

_JOINTS = ("theta1", "theta2", "theta1_dot", "theta2_dot", "foot_height", "contact")


def state_fields(robot: str, obstacles: bool = False) -> tuple[str, ...]:
    """Fields of the ``observation`` part (no goal entries); ``obstacles``: with the
    obstacle slots at the end."""
    sliders = ROBOT_SLIDERS[robot]
    return (sliders + tuple(s + "_dot" for s in sliders) + _JOINTS
            + tuple("mode_" + m.name for m in ROBOT_MODES[robot])
            + (obstacle_field_names() if obstacles else ()))


def goal_fields(robot: str) -> tuple[str, ...]:
    sliders = ROBOT_SLIDERS[robot]
    return tuple(s + "_goal" for s in sliders) + tuple(s + "_error" for s in sliders)


def obs_fields(robot: str, obstacles: bool = False) -> tuple[str, ...]:
    """Fields of the flat observation, in order (``obstacles``: an env with obstacles)."""
    return state_fields(robot) + goal_fields(robot) + (obstacle_field_names() if obstacles else ())


def robot_name(env_id_or_robot: Any) -> str:
    """Resolve 'R1' / 'LMRobot-R1-v0' / 'lm_envs:LMRobot-R1-v0' / an env / a RobotModel."""
    if isinstance(env_id_or_robot, RobotModel):
        return env_id_or_robot.name
    if isinstance(env_id_or_robot, str):
        s = env_id_or_robot.split(":")[-1]
        for name in ROBOT_NAMES:
            if s == name or s == f"LMRobot-{name}-v0":
                return name
        robot = _registered_robot(s)
        if robot is not None:
            return robot
        raise ValueError(f"unknown robot or env id {env_id_or_robot!r}; valid: "
                         f"{list(ROBOT_NAMES) + [f'LMRobot-{n}-v0' for n in ROBOT_NAMES]} or another registered "
                         f"id of an LMRobot env")
    unwrapped = getattr(env_id_or_robot, "unwrapped", None)
    model = getattr(unwrapped, "model", None)
    if isinstance(model, RobotModel):
        return model.name
    raise ValueError(f"cannot tell the robot of {env_id_or_robot!r}: pass 'R1'/'R2'/'R3', "
                     f"an env id, an LMRobot env or a RobotModel")


def _registered_robot(env_id: str) -> str | None:
    """The robot of a registered env id whose entry point is an LMRobot env class."""
    from gymnasium.envs.registration import load_env_creator, registry

    spec = registry.get(env_id)
    if spec is None or not isinstance(spec.entry_point, str):
        return None
    try:
        robot = getattr(load_env_creator(spec.entry_point), "robot", None)
    except (ImportError, AttributeError):
        return None
    return robot if robot in ROBOT_NAMES else None


def has_obstacles(env_id: str, **env_kwargs: Any) -> bool:
    """Whether ``gym.make(env_id, **env_kwargs)`` places circles: its ``obstacles``
    keyword (the registered default, e.g. ``"random"`` of the ``-Obstacles-v0`` ids,
    or ``env_kwargs``') is not None."""
    from gymnasium.envs.registration import registry

    spec = registry.get(env_id.split(":")[-1])
    if spec is None:
        raise ValueError(f"unknown env id {env_id!r}; import lm_envs to register the LMRobot-* ids")
    return {**spec.kwargs, **env_kwargs}.get("obstacles") is not None


def decode_observation(env_id_or_robot: Any, obs: Any) -> dict[str, Any]:
    """Named fields of a flat or goal-format observation (single or batched).

    Returns a dict of arrays (the last axis of ``obs`` is the field axis), plus
    ``mode``: the current :class:`Mode` as an int array (argmax of the one-hot).
    """
    robot = robot_name(env_id_or_robot)
    if isinstance(obs, dict):
        missing = {"observation", "achieved_goal", "desired_goal"} - set(obs)
        if missing:
            raise ValueError(f"goal observation lacks keys {sorted(missing)}")
        state = np.asarray(obs["observation"], dtype=np.float64)
        desired = np.asarray(obs["desired_goal"], dtype=np.float64)
        achieved = np.asarray(obs["achieved_goal"], dtype=np.float64)
        names = state_fields(robot, obstacles=state.shape[-1] == len(state_fields(robot, True)))
        if state.shape[-1] != len(names):
            raise ValueError(f"{robot} observation has {len(names)} fields (with obstacles "
                             f"{len(state_fields(robot, True))}), got shape {state.shape}")
        out = {n: state[..., i] for i, n in enumerate(names)}
        for i, s in enumerate(ROBOT_SLIDERS[robot]):
            out[s + "_goal"] = desired[..., i]
            out[s + "_error"] = desired[..., i] - achieved[..., i]
    else:
        arr = np.asarray(obs, dtype=np.float64)
        names = obs_fields(robot, obstacles=arr.shape[-1:] == (len(obs_fields(robot, True)),))
        if arr.shape[-1:] != (len(names),):
            raise ValueError(f"{robot} flat observation has {len(names)} fields (with obstacles "
                             f"{len(obs_fields(robot, True))}), got shape {arr.shape}")
        out = {n: arr[..., i] for i, n in enumerate(names)}
    onehot = np.stack([out["mode_" + m.name] for m in ROBOT_MODES[robot]], axis=-1)
    modes = np.array([int(m) for m in ROBOT_MODES[robot]])
    out["mode"] = modes[np.argmax(onehot, axis=-1)]
    return out
