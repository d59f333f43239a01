"""The dynamic (torque-level) oracle of paper Sec. 5: time-optimal contact strokes
and torque-limited swings, acting through ``control="torque"`` at the env's 10 Hz.

Pieces, from the bottom up:

* :class:`LeafTable`: the environment's acceleration bounds along a contact leaf
  (:func:`baselines.dynamics.env_dynamics`: link masses, rolling foot, the
  controller's cone margin and preload) tabulated per side of the fold, with fast
  rest-to-rest durations (:func:`baselines.dynamics.phase_plane`, the integration of
  :func:`baselines.dynamics.profile`) and the smallest torques that realise an s''
  with CONE_SLACK of friction-cone slack.
* :class:`StrokeControl`: one contact-ended stroke under the zero-order hold of an
  env step: full acceleration while the next step's state stays below the braking
  curve (PLAN_BRAKE of the braking bound), else the constant s'' that lands the next
  step on it; the last millimetres by two-step deadbeat feedback where the bounds
  allow it. Every s'' is inside the bounds, so the force keeps the cone margin.
  The leaf speed is read from the sliders (heavy, they do not ring with the links).
* :func:`lift_control`: a brake-ended stroke: accelerate, press a step without
  traction, lift the foot straight up while the sliders coast, and let the brakes
  stop them (:class:`Travel`: R1/R2's stabiliser brakes once the foot is CONTACT_GAP
  up; R3's oracle brakes from the next step). The braking half of the stroke goes;
  the stopping point is steered over a receding horizon of steps. R3 sets its own
  brakes and its grooves are frictionless, so its sliders may coast on with the foot
  held COAST_HEIGHT up for whole steps before braking (Travel.coasts): one stroke
  reaches past its leaf, where R1/R2 need another stroke and a swing.
* :class:`SwingPath`: a FREE swing: one smooth foot path (vertical lift-off,
  SWING_HEIGHT in the middle, vertical descent) time-scaled by a bang-bang profile
  whose inverse-dynamics torques use SWING_TORQUE of tau_max, then a hover, a slow
  touch-down and a pressing landing. Tracked at 10 Hz by a two-step least-squares
  fit of the torques through the arm's predicted motion (:func:`predict_arm`, the
  closed-form arm model :func:`arm_terms`). Around it the executor presses gently
  before the lift-off (RELEASE_STEPS), lifts the foot straight up (LIFT_ACCEL) and
  settles after the landing (SETTLE_STEPS): a torque step on the 0.02 kg links
  otherwise slides the foot.
* :class:`DynamicPlanner`: chooses strokes for time: each mode's share of the goal
  (R3: every decomposition into two of LOCOMOTION, MANIPULATION, LOCO_MANIP, both
  orders, with and without lifting off between the two), the first stroke from where
  the foot is or after a swing, the others placed on their side where they are
  fastest, the number of swings that is fastest, or (R3) one stroke across the side
  that coasts the rest; strokes end on the brakes except before a mode switch in
  contact.
* :class:`DynamicExecutor`: one env's state machine (stroke, swing), re-planning
  from the measured state after every stroke and swing, and landing again when a
  stroke loses its foot.

Contact losses and refills: Chipmunk integrates link 2 about its centre of mass, so
each substep the foot centre, l/2 from it, moves along the chord of its rotation,
(l/2) sin(theta1) (w h)^2 / 2 up from the surface (h the substep;
:func:`penetration_drift`). The contact's velocity solve only stops the foot from
approaching, and below the collision slop (``lm_envs.physics.COLLISION_SLOP``, 0.1 mm)
no bias pushes it back in: a stroke spends its penetration, ~5 um an env step at
w ~ 0.22 rad/s, and where it ends the contact is gone for a substep, in which the
stroke's torques fling the 0.02 kg links and the foot slides 1-2 mm (a slip event).
The substep after, the foot lands deep and the penetration is refilled. The executor
predicts that substep from the observed foot height and flies the step that holds it
at REFILL_SHARE of the stroke's s'' and cone slack: the contact loss then flings the
links with a fifth of the force (< 1 mm) and refills all the same. Swings end
HOVER above the surface (their 10 Hz tracking undershoots by up to ~2 mm, and below
CONTACT_GAP sideways motion counts as slip), and the stop after a brake-ended lift-off
is flown on the predicted arm motion (:func:`foot_step_torques`) and ends no lower
than STOP_HEIGHT / 2 (docs/experiments.md).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from baselines.dynamics import (arm_dynamics, arm_terms, env_dynamics, extreme, phase_plane, s_limits,
                                sliding_normal_force)
from baselines.planner import KinematicPlanner
from lm_envs.controller import CONTACT_GAP
from lm_envs.robot import Mode, RobotModel, wrap_angle

# --- bounds and strokes
TABLE_POINTS = 161        # grid points of the bounds table per side of the fold
STROKE_POINTS = 41        # grid points of a duration estimate (the planner's)
ENV_MODEL = "env"         # the bounds model the oracle plans with (baselines.dynamics.MODELS)
CONE_SLACK = 0.3          # [N] friction-cone slack the stroke torques keep (more where the box forces it)
SLIDE_HOLD = 0.1          # [N] least normal force the torques keep with the foot free to slide (where the cone allows)
PLAN_BRAKE = 0.95         # share of the braking bound in the braking curve (the rest: feedback reserve)
END_TOL = 1.5e-3          # [m] a stroke ends this close to its target ...
END_SPEED = 5.0e-3        # [m/s] ... and this slow
DEADBEAT_ZONE = 4.0e-3    # [m] closer than this, and slower than DEADBEAT_SPEED: deadbeat feedback
DEADBEAT_SPEED = 0.02     # [m/s]
LOST_HEIGHT = 3.0e-3      # [m] a stroke whose foot centre is this high has lost its contact
# --- swings
SWING_HEIGHT = 0.05       # [m] foot-centre height of a swing's middle
SWING_TORQUE = 0.6        # share of tau_max the swing's feed-forward torques use (the rest: feedback)
SWING_POINTS = 241        # points of a swing path ...
ESTIMATE_POINTS = 61      # ... and of the planner's swing-time estimates
HOVER = 0.006             # [m] the swing's path ends this high above its landing point, at rest ...
HOVER_HOLD = 0.2          # [s] ... holds there while the tracking settles ...
TOUCH_SPEED = 0.03        # [m/s] ... then descends vertically at this speed ...
SWING_PRESS = 0.006       # [m] ... to this far below the contact line (it lands pressing: a reference that
                          #     stops near the surface makes the tracker brake, and the foot bounces off)
LANDED_HEIGHT = 1.0e-4    # [m] a swing has landed when the foot centre is this low (or touches)
SETTLE_PRESS = 2.0        # [preloads] normal force of the release and settle steps
RELEASE_STEPS = 1         # env steps of that press before a lift-off ...
SETTLE_STEPS = 1          # ... and after a touch-down
LIFT_ACCEL = 0.5          # [m/s^2] a swing's lift-off: one step up at this, one braking (~5 mm, at rest)
LIFT_STEPS = 2            # env steps of that lift-off
LIFT_UP = 8.0             # [m/s^2] vertical foot acceleration of a brake-ended stroke's lift-off
LIFT_SLACK = 2.0e-3       # [m] a brake-ended stroke lifts off when its stop is this close to s1
LIFT_HORIZON = 60         # [steps] the look-ahead of a brake-ended stroke's lift-off
STOP_STEPS = 2            # env steps that stop the arm in the air after a brake-ended stroke ...
STOP_HEIGHT = 0.015       # [m] ... with the foot this high
COAST_HEIGHT = 0.04       # [m] ... or this high over coasting sliders (their brakes' jolt swings the arm down ~15 mm)
UNLOAD_STEPS = 1          # env steps of pressing without traction before that lift-off (a torque step slides the foot)
RAMP = 0.5                # share of s'' in a stroke's first step (the same)
SWING_SETTLE = 0.4        # [s] the planner's allowance for release, lift-off and settle ...
AIR_SETTLE = 0.1          # [s] ... and for the settle of a swing that starts in the air (its stop: Travel.time)
SWING_LIMIT = 4.0         # a swing not landed after this many planned durations (+1 s) is re-planned
PREDICT_SUBSTEPS = 6      # Runge-Kutta steps of the swing's one-step prediction
PREDICT_RATE_LIMIT = 100.0  # [rad/s] a prediction past this rate is out of range
NEWTON_ITERATIONS = 2     # Gauss-Newton iterations of the swing's two-step tracking
SWING_TRUST = 0.25        # [tau_max] largest torque change of one Gauss-Newton step
# --- planning
PLACEMENTS = 13           # candidate start points of a placed stroke on its side
PLACE_MARGIN = 0.02       # [m] of delta: placed strokes keep this far from their side's ends (landing error)
MIN_STROKE = 2.0e-3       # [m] of delta: shorter shares of a goal are left to the tolerance
# --- refills (module docstring)
REFILL_MARGIN = 1.2       # a stroke step refills when the foot's penetration is below this many next-step drifts ...
REFILL_FLOOR = 8.0e-6     # [m] ... plus this (the observed height reads up to ~8 um deeper than the contact under load)
REFILL_MIN_DRIFT = 2.0e-8  # [m] ... and the next step drifts more than this (a foot at rest keeps its contact)
REFILL_FLOOR_RATE = 0.2   # [rad/s] ... at this link-1 rate, in proportion to it (the reading's offset grows with the rate) ...
REFILL_FLOOR_LOW = 2.0e-6  # [m] ... and no less than this (slow strokes' readings are within ~1 um of the contact)
REFILL_SHARE = 0.2        # share of the stroke's s'' and cone slack in a refill step (the contact force drops to ~1/5)
REFILL_LEAD = 2           # refill steps a contact-ended stroke's braking keeps in reserve while one is to come ...
UNLOAD_STEP = 1.0         # [N] largest drop of the normal force from one stroke step to the next (_limit_unload)


@dataclass(frozen=True)
class DynamicConfig:
    """The executor's refill knobs (module docstring; defaults: the module constants of
    the same names). ``make_oracle(env, "dynamic", config=DynamicConfig(...))`` and
    :func:`fly_stroke` take one; tests vary them here instead of patching the module.

    Args:
        refill_floor: [m] penetration kept above the next step's drift at REFILL_FLOOR_RATE.
        refill_floor_low: [m] the smallest such floor (slow strokes).
        refill_floor_rate: [rad/s] the link-1 rate at which the floor is refill_floor.
        refill_share: share of the stroke's s'' and cone slack in a refill step, in (0, 1].
        refill_lead: refill steps of braking reserve of a contact-ended stroke, >= 0.
    """

    refill_floor: float = REFILL_FLOOR
    refill_floor_low: float = REFILL_FLOOR_LOW
    refill_floor_rate: float = REFILL_FLOOR_RATE
    refill_share: float = REFILL_SHARE
    refill_lead: int = REFILL_LEAD

    def __post_init__(self) -> None:
        if not (self.refill_floor >= 0 and self.refill_floor_low >= 0 and self.refill_floor_rate > 0):
            raise ValueError("DynamicConfig: refill_floor and refill_floor_low must be >= 0, refill_floor_rate > 0")
        if not 0.0 < self.refill_share <= 1.0:
            raise ValueError(f"DynamicConfig.refill_share must lie in (0, 1], got {self.refill_share!r}")
        if isinstance(self.refill_lead, bool) or not isinstance(self.refill_lead, int) or self.refill_lead < 0:
            raise ValueError(f"DynamicConfig.refill_lead must be an int >= 0, got {self.refill_lead!r}")


def _side(model: RobotModel, th1: float) -> int:
    """0 for the side with the foot ahead (theta1 < pi/2), 1 behind."""
    return 0 if th1 < 0.5 * math.pi else 1


# ================================================================ the leaf table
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
            for _ in range(40 if inside != outside else 0):
                mid = 0.5 * (inside + outside)
                if slack(mid) >= cone_slack:
                    inside = mid
                else:
                    outside = mid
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
        for _ in range(40):
            mid = 0.5 * (inside + outside)
            if slack(mid) >= 0.0:
                inside = mid
            else:
                outside = mid
        return inside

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

    def lift_duration(self, s0: float, s1: float, travel: "Travel", s_end: float | None = None) -> float:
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


# ============================================================ the stroke control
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


class StrokeControl:
    """A contact stroke to s1 under a zero-order hold of one env step (see the
    module docstring). :meth:`u` gives the step's s'' [m/s^2]."""

    def __init__(self, table: LeafTable, dt: float):
        self.table, self.dt = table, dt

    def u(self, s: float, v: float, s1: float, lead: float = 0.0) -> float:
        """s'' of the step from s at leaf speed v toward s1; ``lead`` [s] aims the
        braking curve lead x (speed) short of s1 (a reserve for steps that will brake
        less, REFILL_LEAD; it vanishes as the stroke stops)."""
        T, tb = self.dt, self.table
        e = s1 - s
        umin, umax = tb.bounds(tb.clamp(s + 0.5 * v * T))
        if abs(e) < DEADBEAT_ZONE and abs(v) < DEADBEAT_SPEED:
            u_db = e / (T * T) - 1.5 * v / T       # two-step deadbeat, where the bounds allow it
            if umin <= u_db <= umax:
                return u_db
        d = 1.0 if e > 0 else -1.0
        w = d * v                                  # speed toward s1
        a_full, b_full = (umax, -umin) if d > 0 else (-umin, umax)

        def gap(ud: float) -> float:               # end-of-step speed above the braking curve
            x = s + d * (w * T + 0.5 * ud * T * T)
            w1 = w + ud * T
            end = s1 - d * lead * max(w1, 0.0)
            if d * (end - x) <= 0.0:
                return w1 + 1.0                    # past the target: too fast
            return w1 - tb.brake_speed(x, end)

        if w < 0.0 or gap(a_full) <= 0.0:
            return d * a_full
        if gap(-b_full) >= 0.0:
            return -d * b_full
        lo, hi = -b_full, a_full
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if gap(mid) > 0.0:
                hi = mid
            else:
                lo = mid
        return d * lo


# ====================================================== the free arm's motion
def arm_accel(model: RobotModel, th1: float, th2: float, w1: float, w2: float,
              tau1: float, tau2: float) -> tuple[float, float]:
    """(theta1'', theta2'') of the arm with its shoulder held under joint torques."""
    m11, m12, m22, h1, h2 = arm_terms(model, th1, th2, w1, w2)
    r1, r2 = tau1 - h1, tau2 - h2
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


def predict_arm(model: RobotModel, x: tuple[float, float, float, float], tau: tuple[float, float],
                dt: float, n: int = PREDICT_SUBSTEPS) -> tuple[float, float, float, float]:
    """The arm's state (theta1, theta2, w1, w2) after ``dt`` under constant torques
    (classical Runge-Kutta, n steps; inf once a rate passes PREDICT_RATE_LIMIT)."""
    h = dt / n
    a, b, c, d = x
    t1, t2 = tau
    for _ in range(n):
        k1a, k1b = arm_accel(model, a, b, c, d, t1, t2)
        c2, d2 = c + 0.5 * h * k1a, d + 0.5 * h * k1b
        k2a, k2b = arm_accel(model, a + 0.5 * h * c, b + 0.5 * h * d, c2, d2, t1, t2)
        c3, d3 = c + 0.5 * h * k2a, d + 0.5 * h * k2b
        k3a, k3b = arm_accel(model, a + 0.5 * h * c2, b + 0.5 * h * d2, c3, d3, t1, t2)
        c4, d4 = c + h * k3a, d + h * k3b
        k4a, k4b = arm_accel(model, a + h * c3, b + h * d3, c4, d4, t1, t2)
        a += h * (c + 2.0 * c2 + 2.0 * c3 + c4) / 6.0
        b += h * (d + 2.0 * d2 + 2.0 * d3 + d4) / 6.0
        c += h * (k1a + 2.0 * k2a + 2.0 * k3a + k4a) / 6.0
        d += h * (k1b + 2.0 * k2b + 2.0 * k3b + k4b) / 6.0
        if abs(c) > PREDICT_RATE_LIMIT or abs(d) > PREDICT_RATE_LIMIT:
            return math.inf, math.inf, math.inf, math.inf
    return a, b, c, d


def foot_accel_torques(model: RobotModel, x: tuple[float, float, float, float], ax: float,
                       ay: float) -> tuple[float, float]:
    """Computed torques for a foot acceleration (ax, ay) [m/s^2] relative to the
    shoulder (taken as unaccelerated) at the arm state x = (theta1, theta2, w1, w2):
    q'' = J^-1 ((ax, ay) - J' q'), tau = M q'' + h, clipped to tau_max."""
    th1, th2, w1, w2 = x
    jx1, jx2, jy1, jy2 = model.jacobian(th1, th2)
    cx, cy = model.foot_acceleration_bias(th1, th2, w1, w2)
    bx, by = ax - cx, ay - cy
    det = jx1 * jy2 - jx2 * jy1
    qdd = np.array([(jy2 * bx - jx2 * by) / det, (jx1 * by - jy1 * bx) / det])
    big_m, h = arm_dynamics(model, th1, th2, w1, w2)
    tau = big_m @ qdd + h
    t_max = model.params.tau_max
    return float(np.clip(tau[0], -t_max, t_max)), float(np.clip(tau[1], -t_max, t_max))


def foot_step_torques(model: RobotModel, x: tuple[float, float, float, float], dx: float, dy: float,
                      dt: float) -> tuple[float, float]:
    """Constant torques that move the free arm's foot by (dx, dy) [m] in ``dt`` [s]
    relative to the shoulder (taken as unaccelerated): Newton on :func:`predict_arm`
    from the computed torques of that mean acceleration (after a fast lift-off the
    rates change too much within a step for computed torques alone)."""
    jx1, jx2, jy1, jy2 = model.jacobian(x[0], x[1])
    fx0, fy0 = model.foot(0.0, x[0], x[1])
    vx, vy = jx1 * x[2] + jx2 * x[3], jy1 * x[2] + jy2 * x[3]
    goal = np.array([fx0 + dx, fy0 + dy])
    t_max = model.params.tau_max

    def residual(tau: np.ndarray) -> np.ndarray:
        x1 = predict_arm(model, x, (float(tau[0]), float(tau[1])), dt)
        if not math.isfinite(x1[0]):
            raise FloatingPointError
        return np.array(model.foot(0.0, x1[0], x1[1])) - goal

    tau = np.array(foot_accel_torques(model, x, 2.0 * (dx - vx * dt) / (dt * dt), 2.0 * (dy - vy * dt) / (dt * dt)))
    try:
        r = residual(tau)
        for _ in range(NEWTON_ITERATIONS + 1):
            jac = np.empty((2, 2))
            for i in range(2):
                d = np.zeros(2)
                d[i] = 1e-4
                jac[:, i] = (residual(tau + d) - r) / 1e-4
            tau_new = np.clip(tau - np.linalg.solve(jac, r), -t_max, t_max)
            r_new = residual(tau_new)
            if float(r_new @ r_new) >= float(r @ r):
                break
            tau, r = tau_new, r_new
    except (FloatingPointError, ValueError, OverflowError, np.linalg.LinAlgError):
        pass                          # keep the last iterate
    return float(tau[0]), float(tau[1])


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


def lift_control(control: "StrokeControl", s: float, v: float, s1: float, travel: Travel,
                 s_end: float | None = None) -> tuple[float, bool]:
    """(s'', lift now) of a brake-ended stroke to s1 under the zero-order hold.

    A lift-off can only start at a step boundary, and a step moves the slider by w T
    (7 cm at 0.7 m/s), far more than one step's s'' can shift it (a T^2 / 2 ~ 1 mm):
    so the stopping point is steered over several steps. Receding horizon: the fewest
    steps k after which a lift-off stops the slider at s1 with one constant s'' in the
    bounds (the stopping point grows with s''), and that s'' for this step; lift now
    when k = 0 fits (within LIFT_SLACK) or no k does (the slider stops short: the
    re-plan makes up the rest). Every lift-off comes before the leaf's end ``s_end``;
    a coasting travel adds whole coasting steps n after it: the fewest k + n."""
    T, tb = control.dt, control.table
    e = s1 - s
    d = 1.0 if e > 0 else -1.0
    rem, w = abs(e), d * v
    room = d * (s_end - s) if s_end is not None else math.inf       # leaf left before the lift-off
    umin, umax = tb.bounds(tb.clamp(s + 0.5 * v * T))
    a_full, b_full = (umax, -umin) if d > 0 else (-umin, umax)

    def reach(ud: float, k: int) -> float:       # contact travel [m] of k steps at ud
        t = k * T
        return w * t + 0.5 * ud * t * t

    def over(ud: float, k: int, n: int = 0) -> float:   # stopping point past s1 [m], n coasting steps
        w_k = w + ud * k * T
        if w_k < 0.0:                              # it would stop (and turn) before the lift-off
            return -rem
        return reach(ud, k) + travel.distance(w_k, n) - rem

    def solve(k: int, n: int, u_hi: float) -> float:    # the s'' in [-b_full, u_hi] with over = 0
        u_lo = -b_full
        for _ in range(30):
            mid = 0.5 * (u_lo + u_hi)
            if over(mid, k, n) > 0.0:
                u_hi = mid
            else:
                u_lo = mid
        return u_lo

    if w > 0.0 and abs(over(0.0, 0)) <= LIFT_SLACK:
        return 0.0, True
    coasts = travel.coasts and w > END_SPEED
    best = None                                    # (k + n, k, n, u cap) of a coasting end
    if coasts:
        n_now = max(0, round(-over(0.0, 0) / (T * w)))
        if abs(over(0.0, 0, n_now)) <= LIFT_SLACK:
            best = (n_now, 0, n_now, 0.0)
    closest = None                                 # (shortfall, u cap) of the largest k that stops short
    for k in range(1, LIFT_HORIZON + 1):
        if best is not None and k >= best[0]:
            break
        t, c = k * T, travel.coast                 # the foot stays on the leaf through the unload
        a_cap = min(a_full, (room - w * (t + c)) / (0.5 * t * t + t * c))
        if a_cap < -b_full:                        # the leaf ends within k steps whatever the s''
            if k == 1:
                return 0.0, True                   # ... even with one more step: lift off now
            break
        hi, lo = over(a_cap, k), over(-b_full, k)
        if hi < 0.0:
            closest = (hi, a_cap)
            w_k = w + a_cap * k * T
            if coasts and w_k > END_SPEED:
                n = math.ceil(-hi / (T * w_k))
                if best is None or k + n < best[0]:
                    best = (k + n, k, n, a_cap)
            continue                               # even full acceleration stops short: more steps
        if lo > 0.0:                               # s1 lies between k - 1 and k steps' reach
            if best is not None:
                break                              # a coasting end reaches it
            now = over(0.0, 0) if w > 0.0 else -math.inf
            if closest is not None and now < closest[0] < 0.0:
                return d * closest[1], False       # accelerate on: the next lift-off stops closer
            if now < 0.0:
                return 0.0, True                   # stop short of s1 rather than pass it
            return control.u(s, v, s1), False      # brake in contact
        return d * solve(k, 0, a_cap), False
    if best is not None:
        _, k, n, a_cap = best
        return (0.0, True) if k == 0 else (d * solve(k, n, a_cap), False)
    return d * a_full, False                       # the lift-off is beyond the horizon: accelerate


# =============================================================== the swing
class SwingPath:
    """A FREE swing of the foot from theta1 = th_a (on S1 or near it) to the S1 point
    of th_b on the same side: one smooth foot path (vertical lift-off and touch-down,
    SWING_HEIGHT at its middle, pressing SWING_PRESS at its end); q(sigma)
    by inverse kinematics on the elbow branch of S1, sigma(t) a bang-bang profile of
    duration ``duration`` whose feed-forward torques stay within SWING_TORQUE tau_max."""

    def __init__(self, model: RobotModel, th_a: float, th2_a: float, th_b: float, points: int = SWING_POINTS):
        p = model.params
        self.model = model
        xa, ya = model.foot(0.0, th_a, th2_a)
        ya = max(0.0, ya)
        xb = -model.leaf_s(th_b)
        self.side = _side(model, th_b)
        sig = np.linspace(0.0, 1.0, points)
        # one smooth path: the height a bump (4 H sigma (1 - sigma)) that starts and ends
        # vertically, the horizontal move a quintic smoothstep (flat at both ends: within
        # the last 2 mm above the surface the foot moves ~1e-5 of the swing sideways)
        xs = xa + (xb - xa) * (sig ** 3 * (10.0 - 15.0 * sig + 6.0 * sig * sig))
        ys = ya * (1.0 - sig) + 4.0 * SWING_HEIGHT * sig * (1.0 - sig) + HOVER * sig ** 4
        self.xb = xb
        self.q = np.array([self._ik(x, y) for x, y in zip(xs, ys)])
        self.q[:, 1] = np.unwrap(self.q[:, 1])
        self.q[:, 0] = np.unwrap(self.q[:, 0])
        self.q[0] = (th_a, th2_a + 2 * math.pi * round((self.q[0, 1] - th2_a) / (2 * math.pi)))
        ds = sig[1] - sig[0]
        self.dq = np.gradient(self.q, ds, axis=0)
        self.ddq = np.gradient(self.dq, ds, axis=0)
        self.sig = sig
        self.duration = self._duration(p.tau_max * SWING_TORQUE, points)

    def _ik(self, x: float, y: float) -> tuple[float, float]:
        return self.model.foot_ik(x, y, behind=self.side == 1)

    def _duration(self, tau_lim: float, points: int) -> float:
        """Shortest bang-bang duration whose feed-forward torques stay within tau_lim
        (the inertial and velocity terms scale with 1 / duration^2)."""
        # unit-duration profile: sigma'' = +-4, sigma'^2 = 8 sigma (accel half), 8 (1 - sigma) (decel)
        worst, hold = 0.0, 0.0
        for k in range(0, points, max(1, points // 30)):
            sg = self.sig[k]
            sdd = 4.0 if sg < 0.5 else -4.0
            sd = math.sqrt(8.0 * min(sg, 1.0 - sg))
            th1, th2 = self.q[k]
            a1 = self.dq[k, 0] * sdd + self.ddq[k, 0] * sd * sd
            a2 = self.dq[k, 1] * sdd + self.ddq[k, 1] * sd * sd
            m11, m12, m22, h1, h2 = arm_terms(self.model, th1, th2, self.dq[k, 0] * sd, self.dq[k, 1] * sd)
            _, _, _, g1, g2 = arm_terms(self.model, th1, th2, 0.0, 0.0)
            worst = max(worst, abs(m11 * a1 + m12 * a2 + h1 - g1), abs(m12 * a1 + m22 * a2 + h2 - g2))
            hold = max(hold, abs(g1), abs(g2))
        room = tau_lim - hold
        if room <= 0:
            raise ValueError("the links' weight leaves no torque for a swing")
        return math.sqrt(worst / room)

    @property
    def touchdown_time(self) -> float:
        """[s] of the hold at HOVER (the tracking settles) and the vertical descent that
        follow the path."""
        return HOVER_HOLD + (HOVER + SWING_PRESS) / TOUCH_SPEED

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q_dot, q_ddot) at time t from the swing's start: the time-scaled path,
        then the vertical descent (held at its end)."""
        big_t = self.duration
        if t > big_t:
            return self._descent(t - big_t)
        tt = max(t, 0.0) / big_t
        if tt < 0.5:
            sg, sd, sdd = 2.0 * tt * tt, 4.0 * tt, 4.0
        else:
            sg, sd, sdd = 1.0 - 2.0 * (1.0 - tt) ** 2, 4.0 * (1.0 - tt), -4.0
        sd, sdd = sd / big_t, sdd / (big_t * big_t)
        q = np.array([np.interp(sg, self.sig, self.q[:, i]) for i in range(2)])
        dq = np.array([np.interp(sg, self.sig, self.dq[:, i]) for i in range(2)])
        ddq = np.array([np.interp(sg, self.sig, self.ddq[:, i]) for i in range(2)])
        return q, dq * sd, dq * sdd + ddq * sd * sd

    def _descent(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        y = max(HOVER - TOUCH_SPEED * max(t - HOVER_HOLD, 0.0), -SWING_PRESS)
        q = self._near_end(self._ik(self.xb, y))
        if y <= -SWING_PRESS:
            return q, np.zeros(2), np.zeros(2)
        q2 = self._near_end(self._ik(self.xb, y - 1e-4))
        return q, (q2 - q) / 1e-4 * TOUCH_SPEED, np.zeros(2)

    def _near_end(self, q: tuple[float, float]) -> np.ndarray:
        """Angles equal to ``q`` modulo 2 pi, nearest the path's end (below the
        contact line atan2 jumps by 2 pi)."""
        end = self.q[-1]
        return np.array([end[0] + wrap_angle(q[0] - end[0]), end[1] + wrap_angle(q[1] - end[1])])

    def torques(self, t: float, q: np.ndarray, qd: np.ndarray, dt: float) -> tuple[float, float]:
        """The step's torques: the torques of this step and the next whose predicted
        motion (:func:`predict_arm`) stays closest to the reference's states at t + dt
        and t + 2 dt (Gauss-Newton least squares from the computed-torque guess,
        velocities weighted by dt); this step's are applied."""
        model, t_max = self.model, self.model.params.tau_max
        x0 = (float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        q1, qd1, _ = self.reference(t + dt)
        q2, qd2, _ = self.reference(t + 2.0 * dt)
        goal = np.array([q1[0], q1[1], dt * qd1[0], dt * qd1[1], q2[0], q2[1], dt * qd2[0], dt * qd2[1]])
        z = np.clip(np.array(self._guess(t, x0, dt) + self._guess(t + dt, x0, dt)), -t_max, t_max)

        def residual(zz: np.ndarray) -> np.ndarray:
            x1 = predict_arm(model, x0, (zz[0], zz[1]), dt)
            x2 = predict_arm(model, x1, (zz[2], zz[3]), dt)
            if not all(math.isfinite(v) for v in x2):
                raise FloatingPointError
            r = np.array([x1[0], x1[1], dt * x1[2], dt * x1[3], x2[0], x2[1], dt * x2[2], dt * x2[3]]) - goal
            for i in (0, 1, 4, 5):
                r[i] = wrap_angle(r[i])
            return r

        try:
            r = residual(z)
        except (FloatingPointError, ValueError, OverflowError):
            return tuple(float(v) for v in np.clip(z[:2], -t_max, t_max))
        for _ in range(NEWTON_ITERATIONS):
            try:
                jac = np.empty((8, 4))
                for i in range(4):
                    dz = np.zeros(4)
                    dz[i] = 1e-5
                    jac[:, i] = (residual(z + dz) - r) / 1e-5
                step = np.linalg.lstsq(jac, r, rcond=None)[0]
                norm = float(np.max(np.abs(step)))
                if norm > SWING_TRUST * t_max:       # a trust region: the guess is near
                    step *= SWING_TRUST * t_max / norm
                z_new = np.clip(z - step, -t_max, t_max)
                r_new = residual(z_new)
            except (FloatingPointError, ValueError, OverflowError, np.linalg.LinAlgError):
                break                 # the prediction left its range: keep the last iterate
            if float(r_new @ r_new) >= float(r @ r):
                break                 # no improvement: keep the last iterate
            z, r = z_new, r_new
        return float(z[0]), float(z[1])

    def _guess(self, t: float, x0: tuple, dt: float) -> tuple[float, float]:
        """Computed torque of the reference's mean acceleration over [t, t + dt]."""
        _, qd_r, _ = self.reference(t)
        q_n, qd_n, _ = self.reference(t + dt)
        a = (qd_n - qd_r) / dt
        big_m, h = arm_dynamics(self.model, x0[0], x0[1], x0[2], x0[3])
        tau = big_m @ a + h
        return float(tau[0]), float(tau[1])


# ============================================================= the planner
@dataclass(frozen=True)
class Stroke:
    """A contact stroke in ``mode`` changing delta by ``d_delta`` [m] from theta1 ``th_a``
    to ``th_b``; ``duration`` its estimate [s]: rest to rest in contact, or, if
    ``brake_end``, accelerating to a lift-off whose brakes stop the sliders at th_b, or
    (``coast`` > 0) lifting off by th_b, the side's end, and coasting ``coast`` on."""

    mode: Mode
    th_a: float
    th_b: float
    d_delta: float
    duration: float
    brake_end: bool = False
    coast: float = 0.0            # [m] of d_delta past th_b, coasting with the foot in the air


@dataclass(frozen=True)
class Swing:
    """A FREE swing from theta1 ``th_a`` to the S1 point of ``th_b``; ``duration`` [s];
    ``airborne``: it starts with the foot already up (after a brake-ended stroke)."""

    th_a: float
    th_b: float
    duration: float
    airborne: bool = False


@dataclass
class DynamicPlan:
    segments: list = field(default_factory=list)

    @property
    def duration(self) -> float:
        return sum(s.duration for s in self.segments)

    @property
    def swings(self) -> int:
        return sum(isinstance(s, Swing) for s in self.segments)


class DynamicPlanner:
    """Chooses the strokes and swings of a goal for time (module docstring)."""

    def __init__(self, model: RobotModel):
        self.model = model
        self.kin = KinematicPlanner(model)
        self.tables = {m: LeafTable(model, m) for m in model.contact_modes}
        # the contact sides in theta1: inside the edge guard, outside the fold band (the
        # contact controller's limits, s_limits(model, "env") in s)
        self.sides = model.contact_theta1_intervals()
        self.travels = {m: travel_of(model, m) for m in model.contact_modes}
        self._best: dict = {}
        self._swing: dict = {}

    # -------------------------------------------------------------- costs
    def s_of(self, th: float) -> float:
        return self.model.leaf_s(th)

    def stroke_time(self, mode: Mode, th_a: float, th_b: float, brake_end: bool = False,
                    coast: float = 0.0) -> float:
        """Estimated duration [s] of a stroke (brake-ended if asked and possible); a
        coasting stroke lifts off by th_b and coasts ``coast`` [m] of delta on."""
        travel = self.travels[mode] if brake_end else None
        s_a, s_b = self.s_of(th_a), self.s_of(th_b)
        if travel is not None:
            if coast > 0.0:
                s1 = s_b + math.copysign(coast * s_per_delta(self.model, th_b), s_b - s_a)
                return self.tables[mode].lift_duration(s_a, s1, travel, s_end=s_b)
            return self.tables[mode].lift_duration(s_a, s_b, travel)
        return self.tables[mode].duration(s_a, s_b)

    def swing_time(self, th_a: float, th_b: float, airborne: bool = False) -> float:
        key = (round(th_a, 2), round(th_b, 2))
        if key not in self._swing:
            th2 = self.model.s1_theta2(key[0])
            sw = SwingPath(self.model, key[0], th2, key[1], ESTIMATE_POINTS)
            self._swing[key] = sw.duration + sw.touchdown_time
        return self._swing[key] + (AIR_SETTLE if airborne else SWING_SETTLE)

    def best_stroke(self, mode: Mode, side: int, length: float) -> tuple[float, float, float]:
        """(th_a, th_b, duration) of the fastest brake-ended stroke changing delta by
        ``length`` (signed) on a side: the start searched on PLACEMENTS points of the
        side (the best placement cached per centimetre of length)."""
        lo, hi = self.sides[side]
        # placed strokes keep PLACE_MARGIN from the side's ends (a landing is that precise)
        u_lo, u_hi = self.kin.U(lo) + PLACE_MARGIN, self.kin.U(hi) - PLACE_MARGIN
        span = u_hi - u_lo

        def place(f: float) -> tuple[float, float, float]:
            room = max(span - abs(length), 0.0)
            ua = u_lo + f * room if length > 0 else u_hi - f * room
            th_a, th_b = self.kin.U_inv(ua, lo, hi), self.kin.U_inv(ua + length, lo, hi)
            return th_a, th_b, self.stroke_time(mode, th_a, th_b, brake_end=True)

        key = (mode, side, round(length, 2))
        if key not in self._best:
            fs = np.linspace(0.0, 1.0, PLACEMENTS)
            self._best[key] = float(fs[int(np.argmin([place(f)[2] for f in fs]))])
        return place(self._best[key])

    # ----------------------------------------------------------- one mode
    def _piece(self, th: float, mode: Mode, d: float, airborne: bool = False, end_brake: bool = True) -> list:
        """The fastest strokes (with swings) for a delta change d in one mode from
        theta1 = th, on th's side: n strokes (the fewest that fit, or one more), the
        first from where the foot is (unless ``airborne``) or after a swing, the others
        placed. Strokes followed by a swing end on the brakes; the last one too if
        ``end_brake`` (else it stops in contact, for a next mode without a swing)."""
        side = _side(self.model, th)
        lo, hi = self.sides[side]
        th = min(max(th, lo), hi)
        u_lo, u_hi, u0 = self.kin.U(lo), self.kin.U(hi), self.kin.U(th)
        span = u_hi - u_lo - 2.0 * PLACE_MARGIN
        avail = (u_hi - u0) if d > 0 else (u0 - u_lo)
        sgn = 1.0 if d > 0 else -1.0
        n_min = max(1, math.ceil(abs(d) / (0.999 * span)))
        best, best_t = [], math.inf
        for n in (n_min, n_min + 1):
            firsts = [None]                   # None: swing first
            if avail > 1e-6 and not airborne:
                firsts += sorted({min(avail, abs(d)) * f for f in (0.25, 0.5, 0.75, 1.0)})
            for d1 in firsts:
                if d1 is not None and (abs(d) - d1 > (n - 1) * 0.999 * span or (n == 1 and d1 < abs(d) - 1e-9)):
                    continue
                lengths = [] if d1 is None else [d1]
                rest = abs(d) - (d1 or 0.0)
                k = n - len(lengths)
                lengths += [rest / k] * k if rest > 1e-9 else []
                segs = self._strokes(th, mode, side, sgn, lengths, d1 is not None, airborne, end_brake)
                total = sum(s.duration for s in segs)
                if total < best_t:
                    best, best_t = segs, total
        travel = self.travels[mode]
        if end_brake and travel is not None and travel.coasts:
            for segs in self._coasting(th, mode, side, d, airborne):
                total = sum(s.duration for s in segs)
                if total < best_t:
                    best, best_t = segs, total
        return best

    def _coasting(self, th: float, mode: Mode, side: int, d: float, airborne: bool) -> list[list]:
        """Candidate one-stroke pieces whose stroke reaches past its leaf by coasting
        (Travel.coasts): from where the foot is to its side's end, or after a swing
        across the whole side (PLACE_MARGIN from its ends)."""
        lo, hi = self.sides[side]
        sgn = 1.0 if d > 0 else -1.0
        end = hi if d > 0 else lo
        u_start = (self.kin.U(lo) + PLACE_MARGIN) if d > 0 else (self.kin.U(hi) - PLACE_MARGIN)
        out = []
        for th_a, swing in ((th, False), (self.kin.U_inv(u_start, lo, hi), True)):
            if not swing and airborne:
                continue
            contact = abs(self.kin.U(end) - self.kin.U(th_a))
            if abs(d) <= contact + MIN_STROKE:
                continue                         # the leaf reaches: the strokes above
            segs = [Swing(th, th_a, self.swing_time(th, th_a, airborne), airborne)] if swing else []
            coast = abs(d) - contact
            segs.append(Stroke(mode, th_a, end, d, self.stroke_time(mode, th_a, end, True, coast), True, coast))
            out.append(segs)
        return out

    def _strokes(self, th: float, mode: Mode, side: int, sgn: float, lengths: list, direct: bool,
                 airborne: bool, end_brake: bool) -> list:
        """Segments of strokes of the given |delta| lengths: the first from th if
        ``direct``, the others (and the first otherwise) placed, swings between."""
        lo, hi = self.sides[side]
        segs, cur, air = [], th, airborne
        for i, length in enumerate(lengths):
            brake = end_brake or i < len(lengths) - 1
            if i == 0 and direct:
                th_a = th
                th_b = self.kin.U_inv(self.kin.U(th) + sgn * length, lo, hi)
            else:
                th_a, th_b, _ = self.best_stroke(mode, side, sgn * length)
                segs.append(Swing(cur, th_a, self.swing_time(cur, th_a, air), air))
            segs.append(Stroke(mode, th_a, th_b, sgn * length, self.stroke_time(mode, th_a, th_b, brake),
                               brake and self.travels[mode] is not None))
            cur, air = th_b, segs[-1].brake_end
        return segs

    def pieces(self, errors: Mapping[str, float], hold: float = 0.0) -> list[list[tuple[Mode, float]]]:
        """Candidate (mode, delta change) sequences that reach the goal errors: two modes
        that reach them exactly, and (R3) one mode whose least-squares delta change
        leaves every slider within ``hold`` [m] of its goal."""
        m = self.model
        if m.name == "R1":
            return [[(Mode.LOCOMOTION, errors["xi"])]]
        if m.name == "R2":
            return [[(Mode.MANIPULATION, -errors["alpha"])]]
        e = np.array([errors["xi"], errors["alpha"]])
        out = []
        modes = m.contact_modes
        for i in range(len(modes)):
            for j in range(i + 1, len(modes)):
                a, b = modes[i], modes[j]
                mat = np.array([m.split(a), m.split(b)]).T
                if abs(np.linalg.det(mat)) < 1e-9:
                    continue
                x = np.linalg.solve(mat, e)
                seq = [(md, float(v)) for md, v in zip((a, b), x) if abs(v) > MIN_STROKE]
                out += [seq, seq[::-1]] if len(seq) == 2 else [seq]
        for md in modes if hold > 0.0 else ():
            c = np.array(m.split(md))
            x = float(c @ e / (c @ c))
            if abs(x) > MIN_STROKE and np.all(np.abs(e - c * x) <= hold):
                out.append([(md, x)])
        return out

    def plan(self, th1: float, errors: Mapping[str, float], airborne: bool = False,
             hold: float = 0.0) -> DynamicPlan:
        """The fastest plan from theta1 (at rest; the foot on the surface, or above it
        if ``airborne``) for the goal errors (goal - position per slider), each slider
        ending within ``hold`` [m] of its goal (:meth:`pieces`). Between two modes'
        pieces the foot either stays in contact (the first piece's last stroke stops in
        contact) or lifts off on the brakes and swings: both are tried."""
        best = DynamicPlan()
        best_t = math.inf
        for seq in self.pieces(errors, hold):
            for keep_contact in ((False, True) if len(seq) > 1 else (False,)):
                segs, th, air = [], th1, airborne
                for i, (mode, d) in enumerate(seq):
                    last = i == len(seq) - 1
                    part = self._piece(th, mode, d, air, end_brake=last or not keep_contact)
                    segs += part
                    strokes = [s for s in part if isinstance(s, Stroke)]
                    if strokes:
                        th, air = strokes[-1].th_b, strokes[-1].brake_end
                plan = DynamicPlan(segs)
                if plan.duration < best_t:
                    best, best_t = plan, plan.duration
        return best


# ============================================================ the executor
HOLD = "hold"                 # an executor segment: nothing to do, no re-plan (fly_stroke's end)


@dataclass
class DynamicReport:
    """What one episode's executor did: planned stroke and swing times [s], planning
    wall time [s], mode switches."""

    stroke_time: float = 0.0
    swing_time: float = 0.0
    plan_time: float = 0.0
    plans: int = 0
    swings: int = 0
    strokes: int = 0
    modes: list = field(default_factory=list)
    recoveries: int = 0               # swings that re-landed a foot lost in a stroke
    refills: int = 0                  # stroke steps at REFILL_SHARE while the penetration runs out
    coast_steps: int = 0              # steps the sliders coasted with the foot in the air (R3)


class DynamicExecutor:
    """One env's dynamic oracle: executes the planner's first segment, re-plans after
    each stroke and swing from the measured state. ``act`` maps decoded observation
    fields to a torque-control action."""

    def __init__(self, planner: DynamicPlanner, hold_tolerance: float, config: DynamicConfig | None = None):
        self.planner = planner
        self.config = config or DynamicConfig()
        self.model = planner.model
        self.hold = hold_tolerance
        p = self.model.params
        self.dt = p.control_dt
        self.controls = {m: StrokeControl(t, self.dt) for m, t in planner.tables.items()}
        self.reset()

    def reset(self) -> None:
        self.segment: Any = None
        self.final = False
        self.landing = False          # the next stroke follows a swing's touch-down
        self.settle = 0               # steps of pressing (no traction) left before the stroke
        self.release = 0              # ... and before a swing's lift-off
        self.lift = 0                 # steps of the vertical lift-off left (up, then braking)
        self.rebuild = False          # the swing's path is re-planned from the lifted foot
        self.stopping = 0             # steps left that stop the arm in the air after a brake-ended stroke
        self.unload = 0               # steps left of a brake-ended stroke's end (unload, lift-off)
        self.coasting: tuple[Mode, float] | None = None   # (mode, direction) of sliders coasting after a lift-off
        self.stop_height = STOP_HEIGHT  # [m] foot height the arm stops at in the air
        self.ramp = False             # the next stroke step is the stroke's first
        self.target_delta = 0.0
        self.swing: SwingPath | None = None
        self.t_swing = 0.0
        self.report = DynamicReport()
        self.last_mode = None
        self.last_torques: tuple[float, float] | None = None   # [N m] the last action's

    # ---------------------------------------------------------------- helpers
    def _errors(self, f: Mapping[str, float]) -> dict[str, float]:
        return {k: f[k + "_goal"] - f[k] for k in self.model.sliders}

    def _delta(self, f: Mapping[str, float]) -> float:
        return f.get("xi", 0.0) - f.get("alpha", 0.0)

    def _leaf_speed(self, f: Mapping[str, float]) -> float:
        """s_dot [m/s] in contact, from the sliders' speeds (delta_dot = (2 l sin th1 + r)
        th1_dot on the leaf): the heavy sliders do not ring with the light links, whose
        rates jump for a step when the torques switch."""
        rate = self.model.leaf_rate(f["theta1"])            # d delta / d theta1
        return (f.get("xi_dot", 0.0) - f.get("alpha_dot", 0.0)) * (rate - self.model.params.foot_radius) / rate

    def _action(self, tau1: float, tau2: float, mode: Mode | None) -> np.ndarray:
        self.last_torques = (tau1, tau2)
        tm = self.model.params.tau_max
        a = [tau1 / tm, tau2 / tm]
        if self.model.sets_own_brakes:
            if mode is None or mode == Mode.FREE:
                a += [1.0, 1.0]
            else:
                base, plat = self.model.released(mode)
                a += [-1.0 if base else 1.0, -1.0 if plat else 1.0]
        return np.clip(np.array(a, dtype=np.float32), -1.0, 1.0)

    def _next(self, f: Mapping[str, float]) -> None:
        """Re-plan from the measured state and begin the plan's first segment."""
        t0 = time.perf_counter()
        plan = self.planner.plan(f["theta1"], self._errors(f), airborne=self._airborne(f), hold=self.hold)
        self.report.plan_time += time.perf_counter() - t0
        self.report.plans += 1
        self.begin(f, plan.segments[0] if plan.segments else None, final=len(plan.segments) == 1)

    def begin(self, f: Mapping[str, float], segment: Any, final: bool = False) -> None:
        """Start ``segment`` (a Stroke, a Swing, or None) from the state ``f``; a ``final``
        stroke holds its end instead of handing over."""
        self.segment, self.final = segment, final
        if isinstance(segment, Stroke):
            d = segment.d_delta
            if final and not segment.brake_end:    # it stops inside the tolerance, not at the goal
                d -= math.copysign(min(self.hold, 0.5 * abs(d)), d)
            self.target_delta = self._delta(f) + d
            self.report.strokes += 1
            self.report.stroke_time += segment.duration
            self._count_mode(segment.mode)
            self.settle = SETTLE_STEPS if self.landing else 0
            self.landing = False
            self.ramp = True
        elif isinstance(segment, Swing):
            self.landing = True
            self.swing = SwingPath(self.model, f["theta1"], f["theta2"], segment.th_b)
            self.t_swing = 0.0
            in_contact = f["contact"] > 0.5
            self.release = RELEASE_STEPS if in_contact else 0
            self.lift = LIFT_STEPS if in_contact else 0
            self.rebuild = False
            self.report.swings += 1
            self.report.swing_time += (self.swing.duration + self.swing.touchdown_time
                                       + (AIR_SETTLE if segment.airborne else SWING_SETTLE))
            self._count_mode(Mode.FREE)

    def _count_mode(self, mode: Mode) -> None:
        if self.last_mode != mode:
            self.report.modes.append(mode.name)
            self.last_mode = mode

    # -------------------------------------------------------------------- act
    def act(self, f: Mapping[str, float]) -> np.ndarray:
        if self.coasting is not None:
            return self._coast(f)
        if self.stopping > 0:         # a brake-ended stroke lifted off: brake, stop the arm
            self.stopping -= 1
            return self._stop(f)
        if self.segment is None:
            self._next(f)
        seg = self.segment
        if isinstance(seg, Swing):
            return self._act_swing(f)
        if isinstance(seg, Stroke):
            return self._act_stroke(f, seg)
        return self._hold(f)              # an empty plan, or HOLD

    def _stroke_target(self, f: Mapping[str, float], seg: Stroke) -> float:
        """s at the end of the stroke from the remaining delta change (so that slip and
        rolling are corrected as the stroke goes); a coasting stroke's end may lie past
        its side's end (s extended by ds/d(delta) there)."""
        pl = self.planner
        side = _side(self.model, seg.th_b)
        lo, hi = pl.sides[side]
        th = min(max(f["theta1"], lo), hi)
        u_end = pl.kin.U(th) + self.target_delta - self._delta(f)
        th_end = pl.kin.U_inv(u_end, lo, hi)
        return pl.s_of(th_end) + (u_end - pl.kin.U(th_end)) * s_per_delta(self.model, th_end)

    def _leaf_end(self, seg: Stroke) -> float:
        """s of the end of the stroke's side in its direction (a coasting stroke lifts off
        before it)."""
        lo, hi = self.planner.sides[_side(self.model, seg.th_b)]
        return self.planner.s_of(hi if seg.d_delta > 0 else lo)

    def _act_stroke(self, f: Mapping[str, float], seg: Stroke) -> np.ndarray:
        th1 = f["theta1"]
        if f["foot_height"] > LOST_HEIGHT:       # the foot left the surface: land again first
            self._land(f)
            return self.act(f)
        s = self.model.leaf_s(th1)
        v = self._leaf_speed(f)
        s1 = self._stroke_target(f, seg)
        if abs(s1 - s) < END_TOL and abs(v) < END_SPEED and not self.final:
            self._next(f)
            if isinstance(self.segment, Stroke) and abs(self._stroke_target(f, self.segment) - s) < END_TOL:
                self.final = True     # nothing a stroke could add: hold here
            return self.act(f)
        table = self.planner.tables[seg.mode]
        if self.settle > 0:           # just landed: press gently, no traction, then stroke
            self.settle -= 1
            return self._press(f, seg.mode)
        if self.unload > 0:           # a brake-ended stroke's end: unload, then lift off
            self.unload -= 1
            if self.unload:
                return self._press(f, seg.mode)
            self.segment, self.stopping = None, STOP_STEPS
            coasts = self.planner.travels[seg.mode].coasts
            self.coasting = (seg.mode, 1.0 if seg.d_delta > 0 else -1.0) if coasts else None
            self.stop_height = COAST_HEIGHT if coasts else STOP_HEIGHT
            t1, t2 = self._lift_torques(f, LIFT_UP)   # straight up, the sliders coasting; then the brakes
            return self._action(t1, t2, seg.mode)
        if seg.brake_end:
            u, lift = lift_control(self.controls[seg.mode], s, v, s1, self.planner.travels[seg.mode],
                                   self._leaf_end(seg))
            if lift:
                self.unload = UNLOAD_STEPS + 1
                return self.act(f)
        else:
            u = self.controls[seg.mode].u(s, v, s1, self._refill_lead(f, table, s, v, s1))
        if self.ramp:                 # the stroke's first step: half the s''
            self.ramp = False
            u *= RAMP
        refill = self._penetration_runs_out(f, table, s, v)
        if refill:
            self.report.refills += 1
            u *= self.config.refill_share
        s_mid = table.clamp(s + 0.5 * v * self.dt)
        t1, t2, _ = table.torques(s_mid, u, self.config.refill_share * CONE_SLACK if refill else CONE_SLACK)
        if not refill:
            t1, t2 = self._limit_unload(table, s_mid, t1, t2)
        return self._action(t1, t2, seg.mode)

    def _limit_unload(self, table: LeafTable, s: float, t1: float, t2: float) -> tuple[float, float]:
        """The stroke's torques moved from the last step's (along the line between them:
        the contact force stays in the cone) so that the normal force drops by at most
        UNLOAD_STEP: a step from braking at the bound (f_y ~ 3 N) to holding (~0.4 N)
        releases the joints' stretch, which lifts the foot out of its penetration in a
        substep."""
        last = self.last_torques
        if last is None:
            return t1, t2
        drop = table.normal_force(s, *last) - table.normal_force(s, t1, t2)
        if drop <= UNLOAD_STEP:
            return t1, t2
        k = UNLOAD_STEP / drop
        return last[0] + k * (t1 - last[0]), last[1] + k * (t2 - last[1])

    def _refill_lead(self, f: Mapping[str, float], table: LeafTable, s: float, v: float, s1: float) -> float:
        """REFILL_LEAD steps of braking reserve [s] while the rest of the stroke spends
        more penetration than the foot has (a refill is still to come, and it may fall
        in the braking), else 0."""
        c = self.config
        if f["contact"] < 0.5 or table.stroke_drift(s, v, s1) <= -f["foot_height"] - c.refill_floor:
            return 0.0
        return c.refill_lead * (1.0 - c.refill_share) * self.dt

    def _penetration_runs_out(self, f: Mapping[str, float], table: LeafTable, s: float, v: float) -> bool:
        """The foot's penetration may end within the next step at the stroke's fastest
        next rate (module docstring)."""
        if f["contact"] < 0.5:
            return False
        lo, hi = table.bounds(s)
        w_next = (abs(v) + max(-lo, hi) * self.dt) / self.model.leaf_s_rate(f["theta1"])
        drift = penetration_drift(self.model, f["theta1"], w_next)
        c = self.config
        floor = max(c.refill_floor_low, c.refill_floor * abs(v) / self.model.leaf_s_rate(f["theta1"]) / c.refill_floor_rate)
        return drift > REFILL_MIN_DRIFT and -f["foot_height"] < REFILL_MARGIN * drift + floor

    def _land(self, f: Mapping[str, float]) -> None:
        """A swing from wherever the arm is to the nearest contact point of its side."""
        lo, hi = self.planner.sides[_side(self.model, f["theta1"])]
        th_b = min(max(f["theta1"], lo), hi)
        self.segment = Swing(f["theta1"], th_b, 0.0)
        self.swing = SwingPath(self.model, f["theta1"], f["theta2"], th_b)
        self.t_swing = 0.0
        self.landing = True
        self.report.recoveries += 1

    def _act_swing(self, f: Mapping[str, float]) -> np.ndarray:
        sw = self.swing
        q = np.array([f["theta1"], f["theta2"]])
        qd = np.array([f["theta1_dot"], f["theta2_dot"]])
        landed = self.t_swing >= sw.duration and (f["contact"] > 0.5 or f["foot_height"] <= LANDED_HEIGHT)
        if landed or self.t_swing > SWING_LIMIT * sw.duration + 1.0:
            self._next(f)
            return self.act(f)
        if self.release > 0:          # unload the contact gently before the lift-off
            self.release -= 1
            return self._press(f, Mode.FREE)
        if self.lift > 0:             # lift the foot straight up, then plan the path from there
            self.lift -= 1
            t1, t2 = self._lift_torques(f, LIFT_ACCEL if self.lift else -LIFT_ACCEL)   # up, then braking
            if not self.lift:
                self.rebuild = True
            return self._action(t1, t2, Mode.FREE)
        if self.rebuild:
            self.rebuild = False
            self.swing = sw = SwingPath(self.model, f["theta1"], f["theta2"], self.segment.th_b)
        t1, t2 = sw.torques(self.t_swing, q, qd, self.dt)
        self.t_swing += self.dt
        return self._action(t1, t2, Mode.FREE)

    def _airborne(self, f: Mapping[str, float]) -> bool:
        return f["contact"] < 0.5 and f["foot_height"] > LOST_HEIGHT

    def _lift_torques(self, f: Mapping[str, float], accel: float) -> tuple[float, float]:
        """Computed torques for a vertical foot acceleration ``accel`` [m/s^2], none sideways."""
        return self._foot_torques(f, 0.0, accel)

    def _foot_torques(self, f: Mapping[str, float], ax: float, ay: float) -> tuple[float, float]:
        """:func:`foot_accel_torques` at the observed arm state."""
        return foot_accel_torques(self.model, (f["theta1"], f["theta2"], f["theta1_dot"], f["theta2_dot"]), ax, ay)

    def _press(self, f: Mapping[str, float], mode: Mode) -> np.ndarray:
        """Press the foot with SETTLE_PRESS preloads and no traction (tau = -J^T f)."""
        t1, t2 = self.model.contact_torques(f["theta1"], f["theta2"], 0.0, SETTLE_PRESS * self.model.params.preload)
        return self._action(t1, t2, mode)

    def _coast(self, f: Mapping[str, float]) -> np.ndarray:
        """After a coasting travel's lift-off: the arm held in the air (:meth:`_stop`),
        the mode's sliders coasting until braking now stops them closer to the stroke's
        end than braking a step later (Travel.brake_now); then the STOP_STEPS."""
        mode, d = self.coasting
        rest = d * (self.target_delta - self._delta(f))
        w = d * (f.get("xi_dot", 0.0) - f.get("alpha_dot", 0.0))
        if w <= END_SPEED or self.planner.travels[mode].brake_now(rest, w):
            self.coasting = None
            return self.act(f)
        self.report.coast_steps += 1
        return self._stop(f, mode)

    def _stop(self, f: Mapping[str, float], mode: Mode | None = None) -> np.ndarray:
        """In the air, sliders braked (or coasting in ``mode``): torques that stop the
        foot and take it to ``self.stop_height`` (two-step deadbeat on its height, the
        step's end no lower than half of it; stopping the joint rates alone let the foot
        fall back and slide along the surface)."""
        x = (f["theta1"], f["theta2"], f["theta1_dot"], f["theta2_dot"])
        jx1, jx2, jy1, jy2 = self.model.jacobian(x[0], x[1])
        vx, vy = jx1 * x[2] + jx2 * x[3], jy1 * x[2] + jy2 * x[3]
        T, h, goal = self.dt, f["foot_height"], self.stop_height
        h_end = max(0.5 * (h + goal) + 0.25 * vy * T, 0.5 * goal)
        return self._action(*foot_step_torques(self.model, x, 0.5 * vx * T, h_end - h, T), mode)

    def _hold(self, f: Mapping[str, float]) -> np.ndarray:
        """Nothing left to do: in the air stop the arm, on the surface press the foot
        with no traction (sliders braked)."""
        if self._airborne(f):
            return self._stop(f)
        mode = self.model.contact_modes[0]
        table = self.planner.tables[mode]
        s = self.model.leaf_s(f["theta1"])
        t1, t2, _ = table.torques(table.clamp(s), 0.0)
        return self._action(t1, t2, None)


# ===================================================== one stroke, for checks
@dataclass
class StrokeRun:
    """One stroke flown in the physics (:func:`fly_stroke`): ``duration`` [s] until it
    is done, ``planned`` its expected duration [s], the slip events, the final leaf
    speed |s_dot| [m/s] and, for a brake-ended stroke, the error of delta at rest
    ``stop_error`` [m] (0 for a contact-ended one, which ends within END_TOL)."""

    duration: float
    planned: float
    slip_events: int
    final_speed: float
    steps: int
    stop_error: float = 0.0


def fly_stroke(env: Any, mode: Mode | int | str, th_a: float, th_b: float, speed_tol: float = 0.01,
               max_steps: int = 400, seed: int = 0, brake_end: bool = False, coast: float = 0.0,
               config: DynamicConfig | None = None) -> StrokeRun:
    """Reset a ``control="torque"`` env at rest with theta1 = th_a (sliders at 0) and fly
    the contact stroke to th_b in ``mode`` with the dynamic oracle's stroke control
    (the executor's own code path, the stroke its last segment). Contact-ended: done
    within END_TOL of th_b slower than ``speed_tol``, ``planned`` is
    rest_to_rest(model="env"); ``brake_end``: done when the sliders are slower than
    ``speed_tol`` after the lift-off, ``planned`` the planner's estimate; ``coast`` [m]
    (brake-ended, where Travel.coasts): the goal lies that much past th_b, reached by
    coasting with the foot in the air."""
    from baselines.dynamics import rest_to_rest
    from lm_envs.observation import decode_observation

    u = env.unwrapped
    if u.control != "torque":
        raise ValueError("fly_stroke needs a control='torque' env")
    model = u.model
    mode = model.check_mode(mode)
    d_delta = model.delta_change(th_a, th_b)
    d_delta += math.copysign(coast, d_delta)
    dx, da = model.split(mode)
    goal = {k: c * d_delta for k, c in zip(("xi", "alpha"), (dx, da)) if k in model.sliders}
    start = {"theta1": th_a, **{k: 0.0 for k in model.sliders}}
    obs, _ = env.reset(seed=seed, options={"start": start, "goal": goal})
    ex = DynamicExecutor(DynamicPlanner(model), 0.0, config)
    f = {k: float(v) for k, v in decode_observation(model, obs).items()}
    seg = Stroke(mode, th_a, th_b, d_delta, 0.0, brake_end and ex.planner.travels[mode] is not None, coast)
    ex.begin(f, seg, final=True)
    s1 = model.leaf_s(th_b)
    slips, done_at, lifted, err, v = 0, None, False, 0.0, 0.0
    for k in range(max_steps):
        obs, _, _, _, info = u.step(ex.act(f))
        f = {k2: float(v) for k2, v in decode_observation(model, obs).items()}
        slips += bool(info["slip_event"])
        if seg.brake_end:
            lifted = lifted or ex.segment is None
            speed = max(abs(f.get(k2 + "_dot", 0.0)) for k2 in model.sliders)
            if lifted and speed < speed_tol:
                done_at, err, v = k + 1, ex._delta(f) - d_delta, ex._leaf_speed(f)
                break
            if lifted:
                ex.segment = HOLD             # nothing to re-plan: hold in the air
            continue
        s = model.leaf_s(f["theta1"])
        v = ex._leaf_speed(f)
        if abs(s - s1) < END_TOL and abs(v) < speed_tol:
            done_at = k + 1
            break
    if seg.brake_end:
        planned = ex.planner.stroke_time(mode, th_a, th_b, brake_end=True, coast=coast)
    else:
        planned = rest_to_rest(model, model.leaf_s(th_a), s1, mode, model=ENV_MODEL).duration
    steps = done_at or max_steps
    return StrokeRun(steps * model.params.control_dt, planned, slips, abs(v), steps, abs(err))
