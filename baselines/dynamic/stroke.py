"""Stroke control laws under the env's 10 Hz zero-order hold: :class:`StrokeControl`
(a contact-ended stroke: braking curve, deadbeat end) and :func:`lift_control` (a
brake-ended stroke: accelerate, lift off, coast onto the brakes)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from baselines.dynamic.config import (
    DEADBEAT_SPEED,
    DEADBEAT_ZONE,
    END_SPEED,
    LIFT_HORIZON,
    LIFT_SLACK,
)
from baselines.dynamic.leaf import LeafTable, Travel, bisect

STROKE_BISECTIONS = 30    # halvings of an s'' search: 2^-30 of the bounds, far below one step's resolution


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
        return d * bisect(lambda ud: not gap(ud) > 0.0, -b_full, a_full, STROKE_BISECTIONS)


@dataclass(frozen=True)
class _Lift:
    """The stopping point of a lift-off in the stroke's direction: speed ``w`` [m/s],
    ``rem`` [m] left to s1, the brake bound ``b_full`` and the travel after the lift-off."""

    T: float
    w: float
    rem: float
    b_full: float
    travel: Travel

    def reach(self, ud: float, k: int) -> float:
        """Contact travel [m] of k steps at ud."""
        t = k * self.T
        return self.w * t + 0.5 * ud * t * t

    def over(self, ud: float, k: int, n: int = 0) -> float:
        """Stopping point past s1 [m] of a lift-off after k steps at ud, then n coasting steps."""
        w_k = self.w + ud * k * self.T
        if w_k < 0.0:                              # it would stop (and turn) before the lift-off
            return -self.rem
        return self.reach(ud, k) + self.travel.distance(w_k, n) - self.rem

    def coast_now(self) -> tuple[int, int, int, float] | None:
        """(n, 0, n, 0) if a lift-off now and n coasting steps stop at s1 (within LIFT_SLACK)."""
        n_now = max(0, round(-self.over(0.0, 0) / (self.T * self.w)))
        return (n_now, 0, n_now, 0.0) if abs(self.over(0.0, 0, n_now)) <= LIFT_SLACK else None

    def solve(self, k: int, n: int, u_hi: float) -> float:
        """The s'' in [-b_full, u_hi] with over = 0."""
        return bisect(lambda ud: not self.over(ud, k, n) > 0.0, -self.b_full, u_hi, STROKE_BISECTIONS)


def lift_control(control: StrokeControl, s: float, v: float, s1: float, travel: Travel,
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
    w = d * v
    room = d * (s_end - s) if s_end is not None else math.inf       # leaf left before the lift-off
    umin, umax = tb.bounds(tb.clamp(s + 0.5 * v * T))
    a_full, b_full = (umax, -umin) if d > 0 else (-umin, umax)
    lift = _Lift(T, w, abs(e), b_full, travel)
    over, solve = lift.over, lift.solve
    if w > 0.0 and abs(over(0.0, 0)) <= LIFT_SLACK:
        return 0.0, True
    coasts = travel.coasts and w > END_SPEED
    best = lift.coast_now() if coasts else None    # (k + n, k, n, u cap) of a coasting end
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
