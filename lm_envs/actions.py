"""The contact-mode action encoding, shared by the envs and the oracle policies."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from lm_envs.robot import Mode, RobotModel, theta2_at_height_of, theta2_rate_at_constant_height_of, wrap_angle

# [1/s] joint-angle servo gain of FREE commands toward a configuration (the oracles'
# FREE legs, and the agent interface's theta2 servo onto the clearance height)
FREE_SERVO_GAIN = 8.0


def action_size(model: RobotModel, control: str = "mode") -> int:
    """Length of the action: in mode control one score per allowed mode, then (u1, u2);
    in torque control (tau1, tau2) / tau_max, and the two brake scores of a robot that
    sets its own brakes (R3)."""
    if control == "torque":
        return 4 if model.sets_own_brakes else 2
    return len(model.modes) + 2


def joint_command_indices(model: RobotModel, control: str = "mode") -> np.ndarray:
    """Indices of the joint commands in the action (see :func:`action_size`): (u1, u2)
    after the mode scores in mode control, (tau1, tau2) before R3's brake scores in
    torque control. The rest are scores."""
    start = 0 if control == "torque" else len(model.modes)
    return np.arange(start, start + 2)


def encode_mode_action(model: RobotModel, mode: Mode | int | str, u: Sequence[float] = (0.0, 0.0),
                       out: np.ndarray | None = None) -> np.ndarray:
    """(mode, u [rad/s]) -> action: chosen mode scores +1, the others -1; u / u_max
    clipped to [-1, 1]."""
    mode = model.check_mode(mode)
    u = np.asarray(u, dtype=np.float64).reshape(-1)
    if u.shape != (2,) or not np.all(np.isfinite(u)):
        raise ValueError(f"u must be 2 finite joint rates [rad/s], got {u!r}")
    a = out if out is not None else np.empty(action_size(model), dtype=np.float32)
    a[:-2] = -1.0
    a[model.modes.index(mode)] = 1.0
    a[-2:] = np.clip(u / model.params.u_max, -1.0, 1.0)
    return a


def clearance_rate(model: RobotModel, th1: float, th2: float, u1: float) -> float:
    """theta2_dot [rad/s] that keeps the foot at the FREE clearance height while theta1
    turns at u1: feed-forward along constant height plus a servo onto it (the agent
    interface's FREE command and the geometric oracle's swings), within +-u_max."""
    p = model.params
    return clearance_rate_of(p.l, p.clearance, p.u_max, th1, th2, u1)


def clearance_rate_of(l: float, clearance: float, u_max: float, th1: float, th2: float, u1: float) -> float:
    """:func:`clearance_rate` on plain floats (the batched agent interface compiles it)."""
    th2_star = theta2_at_height_of(l, th1, clearance)
    u2 = theta2_rate_at_constant_height_of(th1, th2, u1) + FREE_SERVO_GAIN * wrap_angle(th2_star - th2)
    return max(-u_max, min(u_max, u2))
