"""One executor for every planner: a :class:`Plan` -> contact-mode actions at the
control rate, closed loop on the measured state.

* FREE primitive: joint-rate command toward (theta1*, theta2 on S1 at theta1*);
  the env keeps the foot at its clearance; lift-off happens on entering FREE.
* contact primitive: first the mode itself (the env touches down at the foot's
  current x), then a braking-curve command on delta: v = sqrt(2 a |delta* - delta|)
  with a half of the torque cone's braking force (RobotModel.max_contact_fx)
  over m_red, lag-compensated for the 10 Hz hold and the env's velocity loop.
* re-planning from the measured state when the plan is used up short of the goal,
  when a leg ends more than ``END_DEVIATION`` from its planned theta1, when a
  contact leg's error grows past ``REPLAN_ERROR`` or a leg overruns ``LEG_TIMEOUT``;
  planning time of every (re)plan is recorded.
"""
from __future__ import annotations

import math
import time
from typing import Mapping

import numpy as np

from baselines.planner import STROKE_SHARE, KinematicPlanner, Plan, Primitive
from lm_envs.actions import FREE_SERVO_GAIN, clearance_rate, encode_mode_action
from lm_envs.robot import Mode, RobotModel, wrap_angle

FREE_TOL = 0.01          # [rad] a FREE leg ends within this of its theta1 target
DELTA_TOL = 0.004        # [m] a contact leg ends within this of its delta target
SPEED_TOL = 0.008        # [m/s] ... and slower than this
LAG = 0.15               # [s] control hold + velocity-loop lag compensated by braking
FINAL_GAIN = 4.0         # [1/s] slope of the braking curve's linear end
BRAKE_SHARE = 0.75       # share of the torque cone's braking force the curve relies on
END_DEVIATION = 0.15     # [rad] a leg ending this far from its planned theta1 forces a re-plan
REPLAN_ERROR = 0.05      # [m] growth of a contact leg's error that forces a re-plan
LEG_TIMEOUT = 300        # [steps] a leg taking longer forces a re-plan
TOUCH_BAND_MIN = 0.02    # [m of delta] FeedbackExecutor: narrowest touch-down band around a stroke start
FULL_STROKE_BAND = 0.1  # FeedbackExecutor: a full-side stroke may start this share of the side from its far end
TOUCH_SPEED = 0.6        # [rad/s] FeedbackExecutor: touch down only swinging slower than this
HOLD_TOLERANCE = 0.008   # [m] default: executors stop correcting within this of every goal
LIFT_ROOM = 0.03         # [m of delta] FeedbackExecutor: lift off with less room than this left ...
LIFT_SPEED = 0.05        # [m/s] ... once the slider is slower than this
GEOMETRIC_END_DEVIATION = 0.04   # [rad] (hold_clearance executors)
GEOMETRIC_DELTA_DEVIATION = 0.01  # [m]
GEOMETRIC_START_DEVIATION = 0.03  # [rad]
CLEARANCE_SWING_SPEED = 0.5  # [rad/s] theta1 rate of FREE legs held at the clearance (hold_clearance)
RETRY_STEPS = 20         # steps a failed plan (a planner's solved=False) holds before the next attempt
FOLD_LINK_COS = 0.3      # |cos(theta1 + theta2)| below which such a leg follows the S1 family instead
HEIGHT_TOL = 0.005       # [m] ... which end within this of the clearance height
SWITCH_TOL = 0.015       # [m] FeedbackExecutor: a segment this close is left for a bigger one (R3)


def delta_rate(f: Mapping[str, float]) -> float:
    """d(delta)/dt = xi_dot - alpha_dot from decoded observation fields (absent sliders: 0)."""
    return float(f.get("xi_dot", 0.0)) - float(f.get("alpha_dot", 0.0))


class Executor:
    """Executes plans of a :class:`KinematicPlanner` on one env, from observations."""

    def __init__(self, model: RobotModel, planner: KinematicPlanner, hold_tolerance: float = HOLD_TOLERANCE,
                 hold_clearance: bool = False):
        self.model = model
        self.planner = planner
        self.hold_tolerance = hold_tolerance
        # FREE legs at the clearance height (theta2 follows theta1 along it, at most
        # CLEARANCE_SWING_SPEED, ending only back at the clearance) instead of a
        # joint-space servo to the leg's end: the geometric oracle's swings, whose
        # collision checks assume the arm near its S1 shape
        self.hold_clearance = hold_clearance
        # a leg ending farther than this from its planned theta1 [rad] / a contact leg
        # farther than this from its delta target [m] forces a re-plan (with
        # hold_clearance: the geometric plans' later legs assume the exact ends)
        self.end_deviation = GEOMETRIC_END_DEVIATION if hold_clearance else END_DEVIATION
        self.delta_deviation = GEOMETRIC_DELTA_DEVIATION if hold_clearance else math.inf
        # ... and a contact leg starting (after its touch-down) this far from its planned theta1
        self.start_deviation = GEOMETRIC_START_DEVIATION if hold_clearance else math.inf
        self.plan_times: list[float] = []
        self.reset()

    def reset(self) -> None:
        self.plan: Plan | None = None
        self.retry_in = 0
        self.plan_theta1 = 0.0
        self.started = False
        self.k = 0
        self.leg_steps = 0
        self.best_rem = math.inf
        self.replans = 0

    # ----------------------------------------------------------------- action
    def _read(self, f: Mapping[str, float]) -> tuple[dict, dict, float, Mode, bool]:
        """(slider positions, goals, fastest slider speed, current mode, foot contact)."""
        sliders = self.model.sliders
        pos = {s: float(f[s]) for s in sliders}
        goal = {s: float(f[s + "_goal"]) for s in sliders}
        speed = max(abs(float(f[s + "_dot"])) for s in sliders)
        return pos, goal, speed, Mode(int(f["mode"])), float(f["contact"]) > 0.5

    def _hold(self, mode_now: Mode, contact: bool) -> np.ndarray:
        """Zero command in the current contact mode (foot down) or in FREE."""
        hold = mode_now if (contact and mode_now != Mode.FREE) else Mode.FREE
        return encode_mode_action(self.model, hold, (0.0, 0.0))

    def act(self, f: Mapping[str, float]) -> np.ndarray:
        m = self.model
        sliders = m.sliders
        pos, goal, speed, mode_now, contact = self._read(f)
        if (all(abs(goal[s] - pos[s]) <= self.hold_tolerance for s in sliders) and speed < 0.5 * SPEED_TOL):
            self.plan = None
            return self._hold(mode_now, contact)
        if self.retry_in > 0:        # the last plan found nothing: hold, then try again
            self.retry_in -= 1
            return self._hold(mode_now, contact)
        for _ in range(4):  # skip legs that are already done
            if self.plan is None or self.k >= len(self.plan.primitives):
                self._replan(f, pos, goal, contact and mode_now != Mode.FREE)
                if self.retry_in > 0:      # no plan found: hold where it is (in contact if it is)
                    return self._hold(mode_now, contact)
            prim = self.plan.primitives[self.k]
            self.leg_steps += 1
            action = (self._free(prim, f) if prim.mode == Mode.FREE
                      else self._contact(prim, f, mode_now, contact))
            if action is not None:
                return action
            self._next(float(f["theta1"]), float(f.get("xi", 0.0)) - float(f.get("alpha", 0.0)))
        return encode_mode_action(m, mode_now if mode_now != Mode.FREE else Mode.FREE, (0.0, 0.0))

    def _leg_start(self) -> float:
        """theta1 where the current leg starts in the plan."""
        return self.plan.primitives[self.k - 1].theta1 if self.k else self.plan_theta1

    def _next(self, theta1: float | None = None, delta: float | None = None) -> None:
        prim = self.plan.primitives[self.k]
        aimed = self.hold_clearance and prim.mode == Mode.FREE   # checked at its touch-down instead
        if theta1 is not None and not aimed and abs(theta1 - prim.theta1) > self.end_deviation:
            self.plan = None        # the leg ended off plan: re-plan from the measured state
        elif delta is not None and prim.delta is not None and abs(delta - prim.delta) > self.delta_deviation:
            self.plan = None        # a contact leg stopped short (at its side's edge): re-plan
        self.k += 1
        self.started = False
        self.leg_steps = 0
        self.best_rem = math.inf

    def _replan(self, f: Mapping[str, float], pos: dict, goal: dict, in_contact: bool) -> None:
        state = dict(pos)
        state["theta1"] = float(f["theta1"])
        t0 = time.perf_counter()
        self.plan = self.planner.plan(state, goal, in_contact=in_contact)
        self.plan_theta1 = state["theta1"]
        self.started = False
        self.plan_times.append(time.perf_counter() - t0)
        self.replans += 1
        self.k = 0
        self.leg_steps = 0
        self.best_rem = math.inf
        if not getattr(self.plan, "solved", True):   # no plan found (geometric): hold RETRY_STEPS
            self.retry_in = RETRY_STEPS
        if not self.plan.primitives:  # nothing to do kinematically: hold
            self.plan.primitives.append(Primitive(Mode.FREE, float(f["theta1"])))

    def _free(self, prim: Primitive, f: Mapping[str, float]) -> np.ndarray | None:
        th1, th2 = float(f["theta1"]), float(f["theta2"])
        m = self.model
        if self.hold_clearance:
            # aim where the foot hovers over its S1 point at prim.theta1, so that the
            # vertical touch-down lands on the planned leaf
            fx, _ = m.foot(0.0, prim.theta1, m.s1_theta2(prim.theta1))
            aim, _ = m.foot_ik(fx, m.params.clearance, behind=prim.theta1 > 0.5 * math.pi)
            h = m.foot_height(th1, th2)
            if abs(aim - th1) < FREE_TOL and abs(h - m.params.clearance) < HEIGHT_TOL:
                return None
            u1 = max(-CLEARANCE_SWING_SPEED, min(CLEARANCE_SWING_SPEED, FREE_SERVO_GAIN * (aim - th1)))
            if abs(math.cos(th1 + th2)) > FOLD_LINK_COS:
                u2 = clearance_rate(m, th1, th2, u1)
            else:   # link 2 near vertical (near the fold): the height cannot be held by theta2 alone;
                # follow the S1 family (theta2_dot = -2 theta1_dot) and servo onto the clearance
                th2_t = m.theta2_at_height(th1, m.params.clearance)
                umax = m.params.u_max
                u2 = max(-umax, min(umax, -2.0 * u1 + FREE_SERVO_GAIN * wrap_angle(th2_t - th2)))
            return encode_mode_action(m, Mode.FREE, (u1, u2))
        if abs(prim.theta1 - th1) < FREE_TOL and abs(float(f["theta1_dot"])) < 0.3:
            return None
        umax = 0.75 * self.model.params.u_max
        u1 = max(-umax, min(umax, FREE_SERVO_GAIN * (prim.theta1 - th1)))
        th2_t = self.model.theta2_at_height(prim.theta1, self.model.params.clearance)
        u2 = max(-umax, min(umax, FREE_SERVO_GAIN * wrap_angle(th2_t - th2)))
        return encode_mode_action(self.model, Mode.FREE, (u1, u2))

    def _contact(self, prim: Primitive, f: Mapping[str, float], mode_now: Mode, contact: bool) -> np.ndarray | None:
        m = self.model
        if not contact or mode_now != prim.mode:
            return encode_mode_action(m, prim.mode, (0.0, 0.0))   # touch-down / brake switch
        if not self.started:
            self.started = True
            if abs(float(f["theta1"]) - self._leg_start()) > self.start_deviation:
                self.plan = None      # landed off the planned leaf: re-plan from this contact state
                return encode_mode_action(m, prim.mode, (0.0, 0.0))
        delta = float(f.get("xi", 0.0)) - float(f.get("alpha", 0.0))
        ddelta = delta_rate(f)
        rem = prim.delta - delta
        th1 = float(f["theta1"])
        # never leave the contact side (touch-down drift moves theta1 off plan):
        # stop at its edge and re-plan from there
        P = self.planner
        lo, hi = P.side_of(th1) or P.nearest_side(th1)
        if th1 < 0.0 or P.U(th1) + rem > P.U(hi):
            rem = P.U(hi) - P.U(th1 if th1 > 0.0 else math.pi)
        elif P.U(th1) + rem < P.U(lo):
            rem = P.U(lo) - P.U(th1)
        if abs(rem) < DELTA_TOL and abs(ddelta) < SPEED_TOL:
            return None   # done (a clamped leg too: later legs' absolute targets absorb the rest)
        self.best_rem = min(self.best_rem, abs(rem))
        if abs(rem) > self.best_rem + REPLAN_ERROR or self.leg_steps > LEG_TIMEOUT:
            self.plan = None      # tracking lost: re-plan from here on the next call
            return encode_mode_action(m, prim.mode, (0.0, 0.0))
        return self._brake_command(prim.mode, rem, th1, ddelta, lo, hi)

    def _brake_command(self, mode: Mode, rem: float, th1: float, ddelta: float,
                       lo: float, hi: float) -> np.ndarray:
        """Contact command that moves delta by ``rem`` on the side [lo, hi] and stops there."""
        m, P = self.model, self.planner
        brake_dir = -1.0 if rem > 0 else 1.0
        th_end = P.U_inv(P.U(th1) + rem, lo, hi)
        fx = min(m.max_contact_fx(th1, brake_dir), m.max_contact_fx(th_end, brake_dir))
        a = max(0.005, BRAKE_SHARE * fx / m.reduced_mass(mode))
        rem_eff = rem - ddelta * LAG
        rate = m.leaf_rate(th1)
        # braking curve, linear near the target (the sqrt's infinite slope at 0 chatters)
        v = math.copysign(min(0.9 * m.params.u_max * rate, math.sqrt(2.0 * a * abs(rem_eff)),
                              FINAL_GAIN * abs(rem_eff)), rem_eff)
        return encode_mode_action(m, mode, (v / rate, 0.0))


class FeedbackExecutor(Executor):
    """The stroke oracle as a state-feedback law: every action is a function of the
    current observation alone (no plan, no leg index), so a Markov policy (a cloned
    MLP) can represent it and DAgger gets the same label for a state however it was
    reached. The plan-following :class:`Executor` keeps hidden state (which leg it is
    on, where a multi-stroke period was centred); re-planning it from scratch every
    step fails (e.g. a touch-down in progress is re-planned as a FREE swing;
    docs/experiments.md).

    The rules, per contact segment ``d`` (the delta change a contact mode still has
    to make: R1 xi* - xi in LOCOMOTION, R2 -(alpha* - alpha) in MANIPULATION, R3 both):

    * in a contact mode (also while touching down): keep working on that mode's
      segment while it is unfinished; when it is within ``switch_tolerance`` (1.5 cm) and
      another segment is not, switch mode in contact to that one (a switch threshold
      at the hold tolerance itself made the expert's labels flip between the two
      modes while a clone's residual error hovered around it); small remainders are
      fixed to the hold tolerance once no segment is bigger. Stroke ``d``, or up to the edge of the side when ``d`` does not fit in the
      room left, with the braking curve; within ``LIFT_ROOM`` of the edge with ``d``
      left and the slider slow: lift off.
    * in FREE: take the unfinished segment with the largest ``|d|``; swing to its
      stroke start (centred on the side when ``d`` fits in one side, else at the far
      edge) and touch down there in its mode.
    * all segments within ``hold_tolerance`` and the sliders at rest: hold.
    """

    EDGE_SHARE = 0.015   # a full-side stroke starts this share of the side inside its far edge

    def __init__(self, model: RobotModel, planner: KinematicPlanner, hold_tolerance: float = HOLD_TOLERANCE,
                 switch_tolerance: float = SWITCH_TOL):
        super().__init__(model, planner, hold_tolerance)
        self.switch_tolerance = max(hold_tolerance, switch_tolerance)

    def act(self, f: Mapping[str, float]) -> np.ndarray:
        m, P = self.model, self.planner
        pos, goal, speed, mode_now, contact = self._read(f)
        th1 = float(f["theta1"])
        todo = {mode: d for mode, d in P.segments(pos, goal)[0]}
        unfinished = sorted((mode for mode, d in todo.items() if abs(d) > self.hold_tolerance),
                            key=lambda mode: -abs(todo[mode]))
        big = [mode for mode in unfinished if abs(todo[mode]) > self.switch_tolerance]
        if not unfinished and speed < 0.5 * SPEED_TOL:
            return self._hold(mode_now, contact)
        if mode_now == Mode.FREE:
            if not unfinished:
                return encode_mode_action(m, Mode.FREE, (0.0, 0.0))   # FREE brakes the sliders
            seg = (big or unfinished)[0]
            if self.can_touch_down(todo[seg], th1, float(f["theta1_dot"])):
                return encode_mode_action(m, seg, (0.0, 0.0))
            start = self.stroke_start(todo[seg], th1)
            action = self._free(Primitive(Mode.FREE, start), f)
            return action if action is not None else encode_mode_action(m, seg, (0.0, 0.0))
        # a contact mode (touching down or in contact): stay on this mode's segment
        # unless it is within switch_tolerance and another one is not (then switch in
        # contact); small remainders are fixed once no segment is big
        others_big = [mode for mode in big if mode != mode_now]
        others = [mode for mode in unfinished if mode != mode_now]
        d_now = abs(todo.get(mode_now, 0.0))
        if mode_now in todo and (d_now > self.switch_tolerance or (d_now > self.hold_tolerance and not others_big)
                                 or not others):
            seg = mode_now
        else:
            seg = (others_big or others or [next(iter(todo))])[0]
        if seg != mode_now or not contact:
            return encode_mode_action(m, seg, (0.0, 0.0))      # switch in contact / touch-down
        d = todo[seg]
        lo, hi = P.side_of(th1) or P.nearest_side(th1)
        room = max(0.0, P.U(hi) - P.U(th1) if d > 0 else P.U(th1) - P.U(lo))
        rem = d if abs(d) <= room else math.copysign(room, d)
        ddelta = delta_rate(f)
        if abs(d) > room and room < LIFT_ROOM and abs(ddelta) < LIFT_SPEED:
            # near the edge with more to go than fits: lift off, swing back (a band, not
            # a stop at the edge itself, whose last millimetres a clone crawls forever)
            start = self.stroke_start(d, th1)
            action = self._free(Primitive(Mode.FREE, start), f)
            return action if action is not None else encode_mode_action(m, Mode.FREE, (0.0, 0.0))
        return self._brake_command(seg, rem, th1, ddelta, lo, hi)

    def can_touch_down(self, d: float, th1: float, th1_dot: float) -> bool:
        """In FREE: close enough to the stroke start to touch down. The band is a
        quarter of the slack a stroke of ``d`` leaves on the side (at least
        TOUCH_BAND_MIN of delta), so the decision is not a 0.01 rad needle a clone
        has to hit: the stroke then starts a little off centre and still fits. A
        stroke longer than the side may start within FULL_STROKE_BAND of the side
        from its far end (the rest is one more stroke)."""
        P = self.planner
        lo, hi = P.nearest_side(th1)
        if not lo <= th1 <= hi or abs(th1_dot) > TOUCH_SPEED:
            return False
        span = P.span((lo, hi))
        if abs(d) > STROKE_SHARE * span:     # a full-side stroke: anywhere in the last FULL_STROKE_BAND of the far end
            band = FULL_STROKE_BAND * span
        else:
            band = max(TOUCH_BAND_MIN, 0.25 * (STROKE_SHARE * span - abs(d)))
        return abs(P.U(th1) - P.U(self.stroke_start(d, th1))) <= band

    def stroke_start(self, d: float, th1: float) -> float:
        """theta1 where a stroke of delta change ``d`` starts on the side nearest ``th1``:
        centred when it fits (STROKE_SHARE of the side, as the planner), else at the far edge."""
        P = self.planner
        lo, hi = P.nearest_side(th1)
        u_lo, u_hi = P.U(lo), P.U(hi)
        span = u_hi - u_lo
        if abs(d) <= STROKE_SHARE * span:
            return P.U_inv(0.5 * (u_lo + u_hi) - 0.5 * d, lo, hi)
        inset = self.EDGE_SHARE * span
        return P.U_inv(u_lo + inset if d > 0 else u_hi - inset, lo, hi)
