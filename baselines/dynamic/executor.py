""":class:`DynamicExecutor`, one env's state machine (stroke, swing; re-plans after
each), its :class:`DynamicReport`, and :func:`fly_stroke`, one stroke flown in an env."""
from __future__ import annotations

import enum
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines.dynamic.config import (
    AIR_SETTLE,
    COAST_HEIGHT,
    CONE_SLACK,
    END_SPEED,
    END_TOL,
    ENV_MODEL,
    LANDED_HEIGHT,
    LIFT_ACCEL,
    LIFT_STEPS,
    LIFT_UP,
    LOST_HEIGHT,
    RAMP,
    REFILL_MARGIN,
    REFILL_MIN_DRIFT,
    RELEASE_STEPS,
    SETTLE_PRESS,
    SETTLE_STEPS,
    STOP_HEIGHT,
    STOP_STEPS,
    SWING_LIMIT,
    SWING_SETTLE,
    UNLOAD_STEP,
    UNLOAD_STEPS,
    DynamicConfig,
)
from baselines.dynamic.leaf import LeafTable, _side, penetration_drift, s_per_delta
from baselines.dynamic.planner import DynamicPlanner, Stroke, Swing
from baselines.dynamic.stroke import StrokeControl, lift_control
from baselines.dynamic.swing import SwingPath, foot_accel_torques, foot_step_torques
from lm_envs.robot import Mode

HOLD = "hold"                 # an executor segment: nothing to do, no re-plan (fly_stroke's end)


class Phase(enum.Enum):
    """Where :class:`DynamicExecutor` is inside its segment. Phases with a step count
    (``DynamicExecutor.steps_left``) end after that many env steps."""

    PLAN = "plan"                 # no sub-phase: re-plan if there is no segment, else act on it (a hold)
    SETTLE = "settle"             # after a touch-down: SETTLE_STEPS pressing without traction
    STROKE_START = "stroke_start"  # a stroke's first step (RAMP of its s'')
    STROKE = "stroke"             # the stroke's control law
    UNLOAD = "unload"             # a brake-ended stroke's end: UNLOAD_STEPS pressing, then the lift-off
    COAST = "coast"               # in the air, the sliders coasting until braking stops them best (R3)
    STOP = "stop"                 # in the air, sliders braked: STOP_STEPS stopping the arm
    RELEASE = "release"           # before a swing's lift-off: RELEASE_STEPS pressing gently
    LIFT = "lift"                 # the swing's vertical lift-off: LIFT_STEPS (up, then braking)
    REPATH = "repath"             # the swing's path re-planned from the lifted foot, then SWING
    SWING = "swing"               # tracking the swing's path to its touch-down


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
        self.segment: Any = None      # the current Stroke, Swing, HOLD, or None (re-plan)
        self.final = False            # the segment is the plan's last: a stroke holds its end
        self.phase = Phase.PLAN
        self.steps_left = 0           # env steps left in a counted phase
        self.landing = False          # the next stroke follows a swing's touch-down (it settles first)
        self.coasting: tuple[Mode, float] = (Mode.FREE, 0.0)   # COAST: the mode and direction of the sliders
        self.stop_height = STOP_HEIGHT  # [m] foot height the arm stops at in the air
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
            if self.landing and SETTLE_STEPS > 0:
                self._enter(Phase.SETTLE, SETTLE_STEPS)
            else:
                self._enter(Phase.STROKE_START)
            self.landing = False
        elif isinstance(segment, Swing):
            self.landing = True
            self.swing = SwingPath(self.model, f["theta1"], f["theta2"], segment.th_b)
            self.t_swing = 0.0
            if f["contact"] <= 0.5:
                self._enter(Phase.SWING)
            else:
                self._enter_lift_off(RELEASE_STEPS)
            self.report.swings += 1
            self.report.swing_time += (self.swing.duration + self.swing.touchdown_time
                                       + (AIR_SETTLE if segment.airborne else SWING_SETTLE))
            self._count_mode(Mode.FREE)
        else:
            self._enter(Phase.PLAN)

    def _enter(self, phase: Phase, steps: int = 0) -> None:
        self.phase, self.steps_left = phase, steps

    def _enter_lift_off(self, release_steps: int) -> None:
        """A swing from contact: RELEASE, LIFT, REPATH (phases of no steps skipped)."""
        if release_steps > 0:
            self._enter(Phase.RELEASE, release_steps)
        elif LIFT_STEPS > 0:
            self._enter(Phase.LIFT, LIFT_STEPS)
        else:
            self._enter(Phase.SWING)

    def _count_step(self) -> bool:
        """One step of a counted phase: True while steps remain after it."""
        self.steps_left -= 1
        return self.steps_left > 0

    def _count_mode(self, mode: Mode) -> None:
        if self.last_mode != mode:
            self.report.modes.append(mode.name)
            self.last_mode = mode

    # -------------------------------------------------------------------- act
    def act(self, f: Mapping[str, float]) -> np.ndarray:
        if self.phase is Phase.COAST:
            return self._coast(f)
        if self.phase is Phase.STOP:  # a brake-ended stroke lifted off: brake, stop the arm
            if not self._count_step():
                self._enter(Phase.PLAN)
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
        if self.phase is Phase.SETTLE:   # just landed: press gently, no traction, then stroke
            if not self._count_step():
                self._enter(Phase.STROKE_START)
            return self._press(f, seg.mode)
        if self.phase is Phase.UNLOAD:   # a brake-ended stroke's end: unload, then lift off
            if self._count_step():
                return self._press(f, seg.mode)
            return self._lift_off_stroke(f, seg)
        if seg.brake_end:
            u, lift = lift_control(self.controls[seg.mode], s, v, s1, self.planner.travels[seg.mode],
                                   self._leaf_end(seg))
            if lift:
                self._enter(Phase.UNLOAD, UNLOAD_STEPS + 1)
                return self.act(f)
        else:
            u = self.controls[seg.mode].u(s, v, s1, self._refill_lead(f, table, s, v, s1))
        if self.phase is Phase.STROKE_START:   # the stroke's first step: RAMP of the s''
            self._enter(Phase.STROKE)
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

    def _lift_off_stroke(self, f: Mapping[str, float], seg: Stroke) -> np.ndarray:
        """The end of a brake-ended stroke: the foot straight up, the sliders coasting
        (COAST where its travel coasts, else STOP at once); the segment is done."""
        self.segment = None
        coasts = self.planner.travels[seg.mode].coasts
        if coasts:
            self.coasting = (seg.mode, 1.0 if seg.d_delta > 0 else -1.0)
            self._enter(Phase.COAST)
        elif STOP_STEPS > 0:
            self._enter(Phase.STOP, STOP_STEPS)
        else:
            self._enter(Phase.PLAN)
        self.stop_height = COAST_HEIGHT if coasts else STOP_HEIGHT
        t1, t2 = self._lift_torques(f, LIFT_UP)   # straight up, the sliders coasting; then the brakes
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
        self._enter(Phase.SWING)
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
        if self.phase is Phase.RELEASE:   # unload the contact gently before the lift-off
            if not self._count_step():
                self._enter_lift_off(0)
            return self._press(f, Mode.FREE)
        if self.phase is Phase.LIFT:      # lift the foot straight up, then plan the path from there
            up = self._count_step()
            if not up:
                self._enter(Phase.REPATH)
            t1, t2 = self._lift_torques(f, LIFT_ACCEL if up else -LIFT_ACCEL)   # up, then braking
            return self._action(t1, t2, Mode.FREE)
        if self.phase is Phase.REPATH:
            self._enter(Phase.SWING)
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
            if STOP_STEPS > 0:
                self._enter(Phase.STOP, STOP_STEPS)
            else:
                self._enter(Phase.PLAN)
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
