"""The bounds along a contact leaf: :class:`LeafTable` (acceleration bounds, rest-to-rest
durations and the torques of an s''), :class:`Travel` (how a brake-ended stroke's
sliders stop) and the leaf geometry the strokes share (:func:`s_per_delta`,
:func:`penetration_drift`)."""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from baselines.dynamic.config import (
    CONE_SLACK,
    LIFT_UP,
    PLAN_BRAKE,
    SLIDE_HOLD,
    STOP_STEPS,
    STROKE_POINTS,
    TABLE_POINTS,
    UNLOAD_STEPS,
)
from baselines.dynamics import (
    env_dynamics,
    extreme,
    phase_plane,
    s_limits,
    sliding_normal_force,
)
from lm_envs.controller import CONTACT_GAP
from lm_envs.robot import Mode, RobotModel

BISECTIONS = 40      # halvings of a torque-line search: 2^-40 of the line's span


def bisect(ok: Callable[[float], bool], inside: float, outside: float, iterations: int) -> float:
    """Interval halving between a point where ``ok`` holds (``inside``) and one where it
    does not (``outside``): the last ``inside`` after ``iterations`` halvings. The one
    search of the package (torque lines, stroke and lift-off accelerations)."""
    for _ in range(iterations):
        mid = 0.5 * (inside + outside)
        if ok(mid):
            inside = mid
        else:
            outside = mid
    return inside


def _side(model: RobotModel, th1: float) -> int:
    """0 for the side with the foot ahead (theta1 < pi/2), 1 behind."""
    return 0 if th1 < 0.5 * math.pi else 1


class LeafTable:
    """The environment's bounds on s'' along one mode's contact leaf, both sides.

    ``s`` [m] is -2 l cos(theta1) (negative with the foot ahead of the shoulder).
    Tabulated on ``TABLE_POINTS`` points per side between the contact controller's
    guards (:func:`baselines.dynamics.s_limits`), linearly interpolated."""

    def __init__(self, model: RobotModel, mode: Mode):
        self.model, self.mode = model, mode
        lo, hi = s_limits(model, "env")
        self.lo, self.hi = lo, hi
        mag = np.linspace(lo, hi, TABLE_POINTS)
        self.grid = np.concatenate([-mag[::-1], mag])          # side 0 (s < 0) then side 1
        rows = []
        for s in self.grid:
            dyn = env_dynamics(model, mode, float(s))
            slide = sliding_normal_force(model, mode, float(s))
            rows.append([*dyn.s_ddot.a, dyn.s_ddot.c, *dyn.fx.a, dyn.fx.c, *dyn.fy.a, dyn.fy.c,
                         extreme(dyn, -1.0)[0], extreme(dyn, 1.0)[0], *slide.a, slide.c])
        self.coef = np.array(rows)
        self.mu_eff, self.preload, self.tau_max = dyn.mu_eff, dyn.preload, dyn.tau_max

    def _row(self, s: float) -> np.ndarray:
        n = TABLE_POINTS
        part = slice(0, n) if s < 0 else slice(n, 2 * n)
        g = self.grid[part]
        x = min(max(s, g[0]), g[-1])
        k = min(max(int(np.searchsorted(g, x)), 1), n - 1)
        f = (x - g[k - 1]) / (g[k] - g[k - 1])
        c = self.coef[part]
        return c[k - 1] + f * (c[k] - c[k - 1])

    def bounds(self, s: float) -> tuple[float, float]:
        """(u_min, u_max) [m/s^2] at s (clamped into its side's guards)."""
        row = self._row(s)
        return float(row[9]), float(row[10])

    def clamp(self, s: float) -> float:
        """s moved into its side's range [lo, hi] of |s|."""
        return math.copysign(min(max(abs(s), self.lo), self.hi), s if s != 0.0 else -1.0)

    def torques(self, s: float, u: float, cone_slack: float = CONE_SLACK) -> tuple[float, float, float]:
        """(tau1, tau2, u) realising s'' = u at s: the smallest torques whose cone slack
        (f_y - preload - |f_x| / mu_eff) is ``cone_slack`` [N], or the largest slack
        there is; u is first clipped into the bounds."""
        row = self._row(s)
        u = min(max(u, row[9]), row[10])
        p, n, lam_lo, lam_hi = self._torque_line(row, u)

        def slack(lam: float) -> float:
            tau = p + lam * n
            fx = row[3] * tau[0] + row[4] * tau[1] + row[5]
            fy = row[6] * tau[0] + row[7] * tau[1] + row[8]
            return fy - self.preload - abs(fx) / self.mu_eff

        # slack is concave along the line: its maximum is at an end or where f_x = 0
        cands = [lam_lo, lam_hi]
        fxn = row[3] * n[0] + row[4] * n[1]
        if abs(fxn) > 1e-12:
            lam0 = -(row[3] * p[0] + row[4] * p[1] + row[5]) / fxn
            if lam_lo < lam0 < lam_hi:
                cands.append(lam0)
        lam = max(cands, key=slack)
        if slack(lam) > cone_slack:
            # toward the line's minimum-norm point (lam = 0) while the slack stays >= cone_slack
            inside, outside = lam, min(max(0.0, lam_lo), lam_hi)
            if slack(outside) >= cone_slack:
                inside = outside
            if inside != outside:
                inside = bisect(lambda x: slack(x) >= cone_slack, inside, outside, BISECTIONS)
            lam = inside
        lam = self._hold_down(row, p, n, lam, lam_lo, lam_hi, slack)
        tau = np.clip(p + lam * n, -self.tau_max, self.tau_max)
        return float(tau[0]), float(tau[1]), float(u)

    def _hold_down(self, row: np.ndarray, p: np.ndarray, n: np.ndarray, lam: float, lam_lo: float,
                   lam_hi: float, slack) -> float:
        """lam moved along the torque line (same s'') until the sliding normal force
        (:func:`baselines.dynamics.sliding_normal_force`) is SLIDE_HOLD, staying inside
        the cone: where it is lower the bilateral contact holds the foot down only
        through its friction, and Pymunk may lift it off (docs/experiments.md)."""
        def held(x: float) -> float:
            tau = p + x * n
            return row[11] * tau[0] + row[12] * tau[1] + row[13] - SLIDE_HOLD

        grad = row[11] * n[0] + row[12] * n[1]
        if held(lam) >= 0.0 or abs(grad) < 1e-12:
            return lam
        target = min(max(lam - held(lam) / grad, lam_lo), lam_hi)
        if slack(target) >= 0.0:
            return target
        inside, outside = lam, target            # the cone's edge between them
        if slack(inside) < 0.0:
            return lam
        return bisect(lambda x: slack(x) >= 0.0, inside, outside, BISECTIONS)

    def _torque_line(self, row: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray, float, float]:
        """The torques with s'' = u inside the torque box: tau = p + lam n for lam in
        [lam_lo, lam_hi] (p the minimum-norm point, n the unit direction)."""
        a, t = row[0:2], self.tau_max
        nn = float(a @ a)
        p = a * (u - row[2]) / nn
        n = np.array([-a[1], a[0]]) / math.sqrt(nn)
        lam_lo, lam_hi = -math.inf, math.inf
        for i in range(2):
            if abs(n[i]) > 1e-12:
                x1, x2 = (-t - p[i]) / n[i], (t - p[i]) / n[i]
                lam_lo, lam_hi = max(lam_lo, min(x1, x2)), min(lam_hi, max(x1, x2))
            elif abs(p[i]) > t + 1e-9:
                lam_lo, lam_hi = 1.0, 0.0
        if lam_lo > lam_hi:                       # rounding at a vertex: take the bound's torques
            lam_lo = lam_hi = 0.5 * (lam_lo + lam_hi)
        return p, n, lam_lo, lam_hi

    def _magnitudes(self, s0: float, s1: float, points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        grid = np.linspace(s0, s1, points)
        d = 1.0 if s1 > s0 else -1.0
        n = TABLE_POINTS
        part = slice(0, n) if s0 < 0 else slice(n, 2 * n)
        g = self.grid[part]
        umin = np.interp(grid, g, self.coef[part, 9])
        umax = np.interp(grid, g, self.coef[part, 10])
        acc, brake = (umax, -umin) if d > 0 else (-umin, umax)
        return grid, acc, brake

    def duration(self, s0: float, s1: float, brake_share: float = 1.0) -> float:
        """Rest-to-rest time-optimal duration [s] from s0 to s1 (same side)."""
        if abs(s1 - s0) < 1e-9:
            return 0.0
        grid, acc, brake = self._magnitudes(s0, s1, STROKE_POINTS)
        return phase_plane(grid, acc, brake_share * brake, 0.0, 0.0).duration

    def lift_duration(self, s0: float, s1: float, travel: Travel, s_end: float | None = None) -> float:
        """Duration [s] of a brake-ended stroke from rest at s0 toward s1: full
        acceleration to the point where the lift-off and the brakes stop the slider at
        s1 (``travel``), then the lift-off (``travel.time``). A coasting travel may aim
        past the leaf's end ``s_end`` (same side, between s0 and s1): the stroke then
        lifts off there and coasts the rest."""
        if abs(s1 - s0) < 1e-9:
            return 0.0
        coast = travel.coasts and s_end is not None and abs(s_end - s0) < abs(s1 - s0)
        grid, acc, _ = self._magnitudes(s0, s_end if coast else s1, STROKE_POINTS)
        dx = abs(grid[-1] - s0) / (len(grid) - 1)
        w = np.sqrt(2.0 * np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * dx)]))
        rest = np.abs(s1 - grid)
        t = np.concatenate([[0.0], np.cumsum(2.0 * dx / np.maximum(w[1:] + w[:-1], 1e-300))])
        on = rest <= travel.distance(w)
        if not on.any():                                  # the leaf ends first: coast from there
            gap = float(rest[-1] - travel.distance(w[-1]))
            return float(t[-1]) + travel.time(float(w[-1]), gap / (travel.step * max(float(w[-1]), 1e-9)))
        k = int(np.argmax(on))                            # the first grid point on the lift curve
        return float(t[k]) + travel.time(float(w[k]))

    def normal_force(self, s: float, tau1: float, tau2: float) -> float:
        """f_y [N] of the contact under joint torques (tau1, tau2) at s."""
        row = self._row(s)
        return float(row[6] * tau1 + row[7] * tau2 + row[8])

    def stroke_drift(self, s: float, v: float, s1: float, points: int = STROKE_POINTS) -> float:
        """[m] of penetration the rest of a contact stroke spends (module docstring):
        from s at speed v toward s1, at full acceleration up to the braking curve;
        :func:`penetration_drift` summed over the profile's steps (dt = ds / s_dot,
        theta1 from s = -2 l cos(theta1), w1 = s_dot / (2 l sin(theta1)))."""
        if abs(s1 - s) < 1e-9:
            return 0.0
        grid, acc, brake = self._magnitudes(s, s1, points)
        dx = abs(s1 - s) / (points - 1)
        up = np.sqrt(v * v + 2.0 * np.concatenate([[0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * dx)]))
        down = np.sqrt(2.0 * PLAN_BRAKE * np.concatenate([np.cumsum((0.5 * (brake[1:] + brake[:-1]) * dx)[::-1])[::-1], [0.0]]))
        p = self.model.params
        per_metre = []                           # drift per metre of s travelled
        for x, sd in zip(grid, np.minimum(up, down)):
            th1 = math.acos(min(max(-x / (2.0 * p.l), -1.0), 1.0))
            w1 = sd / max(self.model.leaf_s_rate(th1), 1e-9)
            per_metre.append(penetration_drift(self.model, th1, w1) / (p.control_dt * sd) if sd > 0.0 else 0.0)
        f = np.array(per_metre)
        return float(np.sum(0.5 * (f[1:] + f[:-1])) * dx)

    def brake_speed(self, s: float, s1: float) -> float:
        """Speed [m/s] from which braking with PLAN_BRAKE of the bound stops at s1 (0
        past s1)."""
        if abs(s1 - s) < 1e-12:
            return 0.0
        grid, _, brake = self._magnitudes(s, s1, 24)
        dx = abs(s1 - s) / (len(grid) - 1)
        return math.sqrt(2.0 * PLAN_BRAKE * float(np.sum(0.5 * (brake[1:] + brake[:-1]))) * dx)


@dataclass(frozen=True)
class Travel:
    """What a brake-ended stroke's slider does once its end starts at leaf speed w: it
    coasts for ``coast`` [s] (UNLOAD_STEPS of pressing without traction, then the
    lift-off: R1/R2 until the foot is CONTACT_GAP up and the stabiliser brakes, R3 the
    lift-off step, then the oracle brakes), then each moving slider brakes at
    brake_force / its mass. ``k_brake`` = sum of c_i^2 / (2 a_i)
    over the moving sliders (c_i = d slider / d delta). ``coasts``: the brakes can stay
    off after the lift-off (R3 sets its brakes; the grooves are frictionless), so the
    sliders coast on for whole steps with the foot in the air: a stroke's reach is not
    bound by its leaf."""

    coast: float
    k_brake: float
    step: float                   # [s] the env step
    coasts: bool = False

    def distance(self, w, steps: int = 0):
        """delta travelled [m] from the lift-off to rest (w >= 0; arrays too), with
        ``steps`` env steps of coasting before the brakes."""
        return w * (self.coast + steps * self.step) + self.k_brake * w * w

    def time(self, w: float, steps: float = 0.0) -> float:
        """[s] from the start of the end to the arm stopped in the air (the brakes pull
        the sliders back to where they engaged, which the STOP_STEPS take), with
        ``steps`` of coasting."""
        return self.coast + (steps + STOP_STEPS) * self.step

    def brake_now(self, rest: float, w: float) -> bool:
        """A coasting slider (delta ``rest`` [m] short of its end, at w >= 0 toward it)
        brakes at this step: braking from the next step would stop farther from the end."""
        return rest - self.k_brake * w * w <= 0.5 * self.step * w


def travel_of(model: RobotModel, mode: Mode) -> Travel | None:
    """The :class:`Travel` of a mode's brake-ended strokes, or None where no brake can
    end a stroke (R1/R2 without the stabiliser)."""
    p = model.params
    if not model.holds_in_free:
        return None
    # a robot that sets its own brakes sets them when it wants (R3): its sliders coast; a
    # stabiliser brakes as the foot leaves
    coast = p.control_dt * UNLOAD_STEPS + (p.control_dt if model.sets_own_brakes
                                           else math.sqrt(2.0 * CONTACT_GAP / LIFT_UP))
    k = 0.0
    for c, mass in zip(model.split(mode), (model.base_mass, model.platform_mass)):
        if c:
            k += c * c / (2.0 * p.brake_force / mass)
    return Travel(coast, k, p.control_dt, coasts=model.sets_own_brakes)


def s_per_delta(model: RobotModel, th1: float) -> float:
    """ds/d(delta) on S1 at theta1: a coasting stroke's end past its leaf, in s."""
    return model.leaf_s_rate(th1) / model.leaf_rate(th1)


def penetration_drift(model: RobotModel, th1: float, w1: float) -> float:
    """How far [m] one env step at link-1 rate ``w1`` [rad/s] lifts a contact foot
    out of its penetration on S1 (module docstring): link 2 turns at -w1 about its
    centre, l/2 from the foot centre, so each substep h moves the foot centre
    (l/2) sin(theta1) (w1 h)^2 / 2 up."""
    p = model.params
    return p.substeps * 0.5 * p.l * abs(math.sin(th1)) * 0.5 * (w1 * p.dt) ** 2
