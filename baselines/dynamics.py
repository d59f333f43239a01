"""Contact dynamics along a leaf and time-optimal strokes (paper Sec. 5, corrected).

Conventions (ERRATA, Sec. 5): ``s`` is the shoulder's horizontal position relative
to the foot's contact point [m], s = -2 l cos(theta1) on the paper's leaf
(theta2 = -2 theta1); f is the force of the surface ON the foot; on a contact leaf
m_red * s'' = f_x with m_red the reduced mass of the mode's released sliders
(R1: m0, R2: m0, R3: m_xi, m_alpha, or m_xi m_alpha / (m_xi + m_alpha) in
LOCO_MANIP; ``RobotModel.reduced_mass``). The fold is s = 0 (foot under the
shoulder), the stretched arm |s| = 2 l.

Two models of the bounds u_min <= s'' <= u_max:

* ``model="paper"``: massless links, point foot: the closed form of
  ``RobotModel.accel_bounds`` (equal to an LP over the torque box and the friction
  cone, eq. 95-97).
* ``model="env"``: the environment's model: the links' masses and inertias, the foot
  disc (the contact is its lowest material point, so the disc rolls: +r in the
  contact Jacobian), gravity, and the friction cone the contact controller keeps:
  f_y >= preload + |f_x| / ((1 - cone_margin) mu). At rest on the leaf, the
  constrained dynamics [M, -J^T; J, 0] [q''; f] = [Q(tau) + G; 0] make s'' and f
  affine in tau; the bounds are a 2-variable LP over the torque box, solved exactly
  by vertex enumeration. Valid where the contact controller lets a stroke go:
  fold_guard <= |s| <= 2 l cos(edge_guard).

:func:`rest_to_rest` and :func:`profile` give the time-optimal (bang-bang) stroke by
forward/backward phase-plane integration.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np

from lm_envs.params import RobotParams
from lm_envs.robot import ROBOT_NAMES, Mode, RobotModel

MODELS = ("paper", "env")
DEFAULT_MODE = {"R1": Mode.LOCOMOTION, "R2": Mode.MANIPULATION}
PROFILE_POINTS = 2001        # grid points of a phase-plane profile
_FEAS_TOL = 1e-12            # [N, N*m] slack of a vertex of the torque polygon


def leaf_model(robot: str | RobotModel, mode: Mode | int | str | None = None,
               params: RobotParams | dict | None = None) -> tuple[RobotModel, Mode]:
    """(RobotModel, contact Mode) of the arguments, checked (R3 needs a mode)."""
    if isinstance(robot, RobotModel):
        model = robot if params is None else RobotModel(robot.name, RobotParams.from_any(params))
    else:
        if robot not in ROBOT_NAMES:
            raise ValueError(f"unknown robot {robot!r}; valid: {list(ROBOT_NAMES)}")
        model = RobotModel(robot, RobotParams.from_any(params))
    if mode is None:
        if model.name not in DEFAULT_MODE:
            raise ValueError(f"{model.name} needs a contact mode; valid: {[m.name for m in model.contact_modes]}")
        mode = DEFAULT_MODE[model.name]
    mode = model.check_mode(mode)
    if mode == Mode.FREE:
        raise ValueError(f"FREE is no contact mode; valid: {[m.name for m in model.contact_modes]}")
    return model, mode


def s_limits(model: RobotModel, which: str = "paper") -> tuple[float, float]:
    """(smallest, largest) |s| of a stroke: (0, 2 l) open for the paper's model,
    [fold_guard, 2 l cos(edge_guard)] for the environment's controller."""
    p = model.params
    if which == "paper":
        return 0.0, 2.0 * p.l
    return p.fold_guard, 2.0 * p.l * math.cos(p.edge_guard)


def check_s(model: RobotModel, s: Any, which: str = "paper") -> float:
    """``s`` as a float inside the model's valid range, else ValueError naming it."""
    try:
        s = float(s)
    except (TypeError, ValueError):
        raise ValueError(f"s must be a number [m], got {s!r}") from None
    lo, hi = s_limits(model, which)
    if not math.isfinite(s):
        raise ValueError(f"s must be finite, got {s}")
    if which == "paper":
        if s == 0.0 or abs(s) >= hi:
            raise ValueError(f"s = {s} m is outside the leaf: 0 < |s| < 2 l = {hi} m (s = 0 is the fold, "
                             f"|s| = 2 l the stretched arm)")
    elif not lo - 1e-12 <= abs(s) <= hi + 1e-12:
        raise ValueError(f"s = {s} m is outside what the contact controller allows: fold_guard = {lo} <= |s| <= "
                         f"2 l cos(edge_guard) = {hi:.6g} m")
    return s


# -------------------------------------------------------------- the LP
@dataclass(frozen=True)
class Affine:
    """y = a . tau + c for tau = (tau1, tau2)."""

    a: tuple[float, float]
    c: float

    def __call__(self, tau) -> float:
        return self.a[0] * tau[0] + self.a[1] * tau[1] + self.c


@dataclass(frozen=True)
class LeafDynamics:
    """At rest on a contact leaf: s'' [m/s^2] and the contact force (f_x, f_y) [N] as
    affine functions of the joint torques, with the cone the contact must keep:
    f_y >= preload + |f_x| / mu_eff."""

    s_ddot: Affine
    fx: Affine
    fy: Affine
    mu_eff: float
    preload: float
    tau_max: float


def paper_dynamics(model: RobotModel, mode: Mode, s: float) -> LeafDynamics:
    """The paper's massless-link relations (eq. 92/94): f_x = (tau1 - 2 tau2) / S,
    f_y = tau1 / s with S = sqrt(4 l^2 - s^2), s'' = f_x / m_red."""
    p = model.params
    big_s = math.sqrt(4.0 * p.l * p.l - s * s)
    m = model.reduced_mass(mode)
    return LeafDynamics(Affine((1.0 / (m * big_s), -2.0 / (m * big_s)), 0.0), Affine((1.0 / big_s, -2.0 / big_s), 0.0),
                        Affine((1.0 / s, 0.0), 0.0), p.mu, 0.0, p.tau_max)


def arm_mass_matrix(model: RobotModel, th1: float, th2: float) -> np.ndarray:
    """The 4 x 4 mass matrix of the links in the generalized coordinates (xi, alpha,
    theta1, theta2) (theta2 relative), base and platform masses not included: each
    link of mass link_mass with its centre at mid-length and inertia m l^2 / 12, as
    the physics builds them (alpha moves no link: its row and column are 0)."""
    p = model.params
    l, m = p.l, p.link_mass
    s1, c1 = math.sin(th1), math.cos(th1)
    s12, c12 = math.sin(th1 + th2), math.cos(th1 + th2)
    inertia = m * l * l / 12.0
    j1x = np.array([1.0, 0.0, -0.5 * l * s1, 0.0])
    j1y = np.array([0.0, 0.0, 0.5 * l * c1, 0.0])
    j2x = np.array([1.0, 0.0, -l * s1 - 0.5 * l * s12, -0.5 * l * s12])
    j2y = np.array([0.0, 0.0, l * c1 + 0.5 * l * c12, 0.5 * l * c12])
    w1, w2 = np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
    return (m * (np.outer(j1x, j1x) + np.outer(j1y, j1y) + np.outer(j2x, j2x) + np.outer(j2y, j2y))
            + inertia * (np.outer(w1, w1) + np.outer(w2, w2)))


def arm_terms(model: RobotModel, th1: float, th2: float, w1: float, w2: float
              ) -> tuple[float, float, float, float, float]:
    """(M11, M12, M22, h1, h2) of the arm with its shoulder held, in closed form on
    floats (the dynamic oracle's swing predictor calls it thousands of times a step):
    M q'' + h = tau for q = (theta1, theta2 relative), h the Coriolis and centrifugal
    terms and the links' weight; M is arm_mass_matrix's angle block (tested)."""
    p = model.params
    l, m, g = p.l, p.link_mass, p.gravity
    inertia = m * l * l / 12.0
    c2 = math.cos(th2)
    m22 = 0.25 * m * l * l + inertia
    m12 = m * l * l * (0.25 + 0.5 * c2) + inertia
    m11 = m * l * l * (1.5 + c2) + 2.0 * inertia
    k = 0.5 * m * l * l * math.sin(th2)
    c1, c12 = math.cos(th1), math.cos(th1 + th2)
    h1 = -k * (2.0 * w1 * w2 + w2 * w2) + m * g * l * (1.5 * c1 + 0.5 * c12)
    h2 = k * w1 * w1 + 0.5 * m * g * l * c12
    return m11, m12, m22, h1, h2


def arm_dynamics(model: RobotModel, th1: float, th2: float, w1: float, w2: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(M, h) of :func:`arm_terms` as arrays: M q'' + h = tau."""
    m11, m12, m22, h1, h2 = arm_terms(model, th1, th2, w1, w2)
    return np.array([[m11, m12], [m12, m22]]), np.array([h1, h2])


def _contact_system(model: RobotModel, mode: Mode, s: float):
    """(mass matrix, contact Jacobian, gravity forces, kept coordinates) of the env's
    model at rest on the leaf: coordinates (xi, alpha, theta1, theta2) without the
    braked sliders, the contact at the disc's lowest material point."""
    p = model.params
    l, r, m, g = p.l, p.foot_radius, p.link_mass, p.gravity
    th1 = math.acos(max(-1.0, min(1.0, -s / (2.0 * l))))
    c1, c12 = math.cos(th1), math.cos(th1)        # theta1 + theta2 = -theta1 on S1
    mass = arm_mass_matrix(model, th1, -2.0 * th1)
    base_rel, plat_rel = model.released(mode)
    if base_rel:
        mass[0, 0] += model.base_mass
    if plat_rel:
        mass[1, 1] += model.platform_mass
    # the disc's lowest material point: the foot centre's Jacobian plus r on the angle columns
    jx1, jx2, jy1, jy2 = model.jacobian(th1, -2.0 * th1)      # the foot centre's (RobotModel)
    jc = np.array([[1.0, -1.0, jx1 + r, jx2 + r], [0.0, 0.0, jy1, jy2]])
    gravity = -g * m * np.array([0.0, 0.0, 0.5 * l * c1 + l * c1 + 0.5 * l * c12, 0.5 * l * c12])
    keep = [i for i, free in enumerate((base_rel, plat_rel, True, True)) if free]
    return mass[np.ix_(keep, keep)], jc[:, keep], gravity[keep], keep


def _torque_response(mass, jc, gravity, keep):
    """solve(tau1, tau2) -> (s'', the contact forces) of the constrained dynamics
    M q'' - jc^T f = Q + gravity, jc q'' = 0."""
    n, k = len(keep), jc.shape[0]
    kkt = np.zeros((n + k, n + k))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = mass, -jc.T, jc
    i_xi = keep.index(0) if 0 in keep else None
    i_al = keep.index(1) if 1 in keep else None

    def solve(tau1: float, tau2: float) -> tuple:
        rhs = np.zeros(n + k)
        rhs[:n] = gravity
        rhs[n - 2] += tau1
        rhs[n - 1] += tau2
        x = np.linalg.solve(kkt, rhs)
        sdd = (x[i_xi] if i_xi is not None else 0.0) - (x[i_al] if i_al is not None else 0.0)
        return (sdd, *x[n:])

    return solve


def _affine_maps(solve, count: int) -> list:
    c0, e1, e2 = solve(0.0, 0.0), solve(1.0, 0.0), solve(0.0, 1.0)
    return [Affine((e1[k] - c0[k], e2[k] - c0[k]), c0[k]) for k in range(count)]


def env_dynamics(model: RobotModel, mode: Mode, s: float) -> LeafDynamics:
    """The environment's model at rest on the leaf (see the module docstring)."""
    p = model.params
    maps = _affine_maps(_torque_response(*_contact_system(model, mode, s)), 3)
    return LeafDynamics(*maps, p.mu_eff, p.preload, p.tau_max)


def sliding_normal_force(model: RobotModel, mode: Mode, s: float) -> Affine:
    """f_y [N] as an affine function of the torques if the contact held the foot only
    vertically (the foot free to slide). Where it is small the bilateral solution
    holds the foot down only through its friction, and Chipmunk's sequential impulses
    may find the other one: the foot slides and lifts off (docs/experiments.md)."""
    mass, jc, gravity, keep = _contact_system(model, mode, s)
    return _affine_maps(_torque_response(mass, jc[1:], gravity, keep), 2)[1]


def leaf_dynamics(model: RobotModel, mode: Mode, s: float, which: str = "paper") -> LeafDynamics:
    if which not in MODELS:
        raise ValueError(f"model={which!r} is not valid; choose one of {list(MODELS)}")
    return paper_dynamics(model, mode, s) if which == "paper" else env_dynamics(model, mode, s)


def extreme(dyn: LeafDynamics, sign: float) -> tuple[float, tuple[float, float]]:
    """max (sign = +1) or min (sign = -1) of s'' over the torque box and the cone, and
    the torques that reach it: an exact LP by enumerating the vertices of the polygon."""
    t = dyn.tau_max
    # constraints as a . tau <= b
    rows = [((1.0, 0.0), t), ((-1.0, 0.0), t), ((0.0, 1.0), t), ((0.0, -1.0), t)]
    for k in (1.0, -1.0):      # preload + k f_x / mu_eff - f_y <= 0
        a = (k * dyn.fx.a[0] / dyn.mu_eff - dyn.fy.a[0], k * dyn.fx.a[1] / dyn.mu_eff - dyn.fy.a[1])
        rows.append((a, -(dyn.preload + k * dyn.fx.c / dyn.mu_eff - dyn.fy.c)))
    best, arg = -math.inf, None
    for (a1, b1), (a2, b2) in combinations(rows, 2):
        det = a1[0] * a2[1] - a1[1] * a2[0]
        if abs(det) < 1e-15:
            continue
        tau = ((b1 * a2[1] - a1[1] * b2) / det, (a1[0] * b2 - b1 * a2[0]) / det)
        scale = 1.0 + abs(tau[0]) + abs(tau[1])
        if all(a[0] * tau[0] + a[1] * tau[1] <= b + _FEAS_TOL * scale for a, b in rows):
            value = sign * dyn.s_ddot(tau)
            if value > best:
                best, arg = value, tau
    if arg is None:
        raise ValueError("no torque inside the box keeps the contact in its cone here (preload too high?)")
    return sign * best, arg


# ------------------------------------------------------------- the bounds
def accel_bounds(robot: str | RobotModel, s: float, mode: Mode | int | str | None = None,
                 params: RobotParams | dict | None = None, model: str = "paper") -> tuple[float, float]:
    """(u_min, u_max): the bounds on s'' [m/s^2] along the contact leaf at ``s`` [m].

    ``robot`` "R1"/"R2"/"R3" (or a RobotModel), ``mode`` a contact mode (required for
    R3; R1 LOCOMOTION and R2 MANIPULATION by default), ``params`` the RobotParams
    (default: the environment's). ``model="paper"``: the closed form of
    ``RobotModel.accel_bounds`` with the mode's reduced mass; ``model="env"``: the
    environment's model by LP (module docstring)."""
    if model not in MODELS:
        raise ValueError(f"model={model!r} is not valid; choose one of {list(MODELS)}")
    rm, md = leaf_model(robot, mode, params)
    s = check_s(rm, s, model)
    if model == "paper":
        return rm.accel_bounds(s, rm.reduced_mass(md))
    dyn = env_dynamics(rm, md, s)
    return extreme(dyn, -1.0)[0], extreme(dyn, 1.0)[0]


def bound_torques(robot: str | RobotModel, s: float, sign: float, mode: Mode | int | str | None = None,
                  params: RobotParams | dict | None = None, model: str = "paper") -> tuple[float, tuple[float, float]]:
    """(s'' at the bound, (tau1, tau2)) for the largest (sign > 0) or smallest s''."""
    rm, md = leaf_model(robot, mode, params)
    s = check_s(rm, s, model)
    return extreme(leaf_dynamics(rm, md, s, model), 1.0 if sign > 0 else -1.0)


# ------------------------------------------------------------- the profiles
@dataclass
class Profile:
    """A time-optimal stroke along the leaf, sampled on a grid of s.

    ``duration`` [s]; ``switch`` the s [m] where the acceleration switches to the
    deceleration; arrays ``t`` [s], ``s`` [m], ``s_dot`` [m/s], ``u`` (s'' applied
    [m/s^2]) and ``tau`` (N x 2 joint torques [N*m]); ``accel_curve`` and
    ``decel_curve``: the full forward and backward phase-plane curves (s_dot on the
    same grid) whose crossing is the switch."""

    duration: float
    switch: float
    t: np.ndarray
    s: np.ndarray
    s_dot: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    accel_curve: np.ndarray
    decel_curve: np.ndarray
    robot: str = ""
    mode: Mode = Mode.LOCOMOTION
    model: str = "paper"


def profile(robot: str | RobotModel, s0: float, v0: float, s1: float, v1: float,
            mode: Mode | int | str | None = None, params: RobotParams | dict | None = None,
            model: str = "paper", points: int = PROFILE_POINTS) -> Profile:
    """The time-optimal profile from (s0, v0) to (s1, v1) [m, m/s] on one side of the
    fold: full acceleration from the start, full deceleration into the end, switching
    where the forward and backward phase-plane curves meet. Both velocities must point
    from s0 to s1 (or be 0); a request the bounds cannot meet (the stroke cannot stop,
    or cannot reach v1, in time) raises ValueError saying which."""
    rm, md = leaf_model(robot, mode, params)
    s0, s1 = check_s(rm, s0, model), check_s(rm, s1, model)
    for name, v in (("v0", v0), ("v1", v1)):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            raise ValueError(f"{name} must be a finite speed [m/s], got {v!r}")
    if s0 == s1:
        raise ValueError("s0 == s1: a stroke needs a length")
    if s0 * s1 < 0:
        raise ValueError(f"s0 = {s0} and s1 = {s1} lie on both sides of the fold (s = 0): a contact stroke "
                         f"cannot cross it; split it with a FREE swing")
    d = 1.0 if s1 > s0 else -1.0
    if v0 * d < 0 or v1 * d < 0:
        raise ValueError(f"v0 = {v0} and v1 = {v1} must point from s0 to s1 (or be 0)")
    grid = np.linspace(s0, s1, max(3, int(points)))
    bounds = [leaf_dynamics(rm, md, float(x), model) for x in grid]
    acc = [extreme(b, d) for b in bounds]          # accelerate toward s1
    dec = [extreme(b, -d) for b in bounds]         # brake
    a = np.array([d * u for u, _ in acc])          # >= 0 along the direction
    b = np.array([-d * u for u, _ in dec])         # >= 0
    pp = phase_plane(grid, a, b, abs(v0), abs(v1), s1)
    tau = np.array([acc[i][1] if pp.before[i] else dec[i][1] for i in range(len(grid))])
    u = np.where(pp.before, d * a, -d * b)
    return Profile(pp.duration, pp.switch, pp.t, grid, d * pp.w, u, tau, d * np.sqrt(pp.w_acc2),
                   d * np.sqrt(pp.w_dec2), rm.name, md, model)


@dataclass
class PhasePlane:
    """The bang-bang solution on a grid: ``w`` the speed along the grid [m/s],
    ``before`` the points before the switch, ``w_acc2``/``w_dec2`` the squared speeds of
    the forward and backward curves."""

    duration: float
    switch: float
    t: np.ndarray
    w: np.ndarray
    before: np.ndarray
    w_acc2: np.ndarray
    w_dec2: np.ndarray


def phase_plane(grid: np.ndarray, a: np.ndarray, b: np.ndarray, v0: float, v1: float,
                s1: float | None = None) -> PhasePlane:
    """Forward/backward phase-plane integration on a uniform grid from grid[0] to
    grid[-1]: ``a`` and ``b`` the acceleration and braking magnitudes (> 0) at the
    grid points, ``v0``/``v1`` the speeds (>= 0) at the ends. Raises ValueError when
    the stroke cannot stop (reach v1) in time."""
    s1 = float(grid[-1]) if s1 is None else s1
    if np.any(a <= 0) or np.any(b <= 0):
        raise ValueError("the bounds give no acceleration or no braking somewhere on this stroke")
    dx = abs(float(grid[-1] - grid[0])) / (len(grid) - 1)
    w_acc2 = v0 * v0 + 2.0 * np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * dx)])
    tail = np.concatenate([np.cumsum((0.5 * (b[1:] + b[:-1]) * dx)[::-1])[::-1], [0.0]])
    w_dec2 = v1 * v1 + 2.0 * tail
    if w_dec2[0] < v0 * v0 - 1e-12:
        raise ValueError(f"infeasible: from v0 = {v0} m/s the stroke cannot stop (reach v1 = {v1}) by s1 = {s1} "
                         f"even braking fully from s0")
    if w_acc2[-1] < v1 * v1 - 1e-12:
        raise ValueError(f"infeasible: accelerating fully from s0 the stroke reaches only "
                         f"{math.sqrt(max(w_acc2[-1], 0.0)):.4g} m/s at s1, not v1 = {v1}")
    gap = w_acc2 - w_dec2                          # increasing; the switch is its zero
    k = int(np.searchsorted(gap, 0.0))
    k = min(max(k, 1), len(grid) - 1)
    frac = 0.0 if gap[k] == gap[k - 1] else -gap[k - 1] / (gap[k] - gap[k - 1])
    switch = float(grid[k - 1] + frac * (grid[k] - grid[k - 1]))
    w = np.sqrt(np.maximum(np.minimum(w_acc2, w_dec2), 0.0))
    dt = 2.0 * dx / np.maximum(w[1:] + w[:-1], 1e-300)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    before = np.abs(grid - grid[0]) < abs(switch - grid[0])
    return PhasePlane(float(t[-1]), switch, t, w, before, np.maximum(w_acc2, 0.0), np.maximum(w_dec2, 0.0))


def rest_to_rest(robot: str | RobotModel, s0: float, s1: float, mode: Mode | int | str | None = None,
                 params: RobotParams | dict | None = None, model: str = "paper",
                 points: int = PROFILE_POINTS) -> Profile:
    """The time-optimal stroke from rest at s0 to rest at s1 (see :func:`profile`)."""
    return profile(robot, s0, 0.0, s1, 0.0, mode, params, model, points)
