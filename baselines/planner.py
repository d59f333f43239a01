"""Kinematic BVP planners of paper Sec. 4, corrected by ERRATA.md.

Both methods work in delta = xi - alpha, the shoulder position in the surface
frame: a goal becomes *segments* (contact mode, change of delta):
R1 (LOCOMOTION, xi* - xi); R2 (MANIPULATION, -(alpha* - alpha)); R3 both, in the
order that needs fewer mode switches. Along a contact leaf delta = U(theta1) + c
with U(th) = -2 l cos th + r th (RobotModel.delta_change), increasing in theta1.

Contact motion stays on one side of the fold theta1 = pi/2 (RobotModel.fold_limits:
Pymunk cannot hold the contact there, and the bracket field 2 l cos th1 vanishes)
and inside theta1 in [THETA_MIN, pi - THETA_MIN].

``method="stroke"``: b1 and b2 span TS1 away from sin th1 = 0, so no bracket is
needed: contact strokes, with FREE swings (b2) in between only when a stroke
would leave its side. The strokes of a contact period are centred on the side
(well-conditioned final angles: the last stroke ends as far from both the fold
and the stretched arm as its length allows).

``method="bracket"``: the paper's Philip Hall construction: a FREE move to the
base angle (the h2 = d theta1 leg), then loops realising h3 [b2, b1]. ERRATA
corrections: the bracket sign ([b1, b2] = -2 l cos th1 d_xi for R1), the dropped
F(theta1_i) term of h3, the loop direction (free-first exactly when
d_delta * cos th1 > 0, i.e. h > 0; for R3 the test uses h4 / h5), excursions sent
away from pi/2, large moves split into N loops. ``sizing="exact"`` solves
8 l sin^2(eps/2) |cos(th_b -+ eps)| = |d_delta| / N per loop (exact in one pass);
``sizing="philip_hall"`` uses eps = sqrt(|h3| / N) from the formal solution
(second order; converges under re-planning with order ~1.5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from lm_envs.robot import Mode, RobotModel

THETA_MIN = 0.35          # [rad] contact keeps theta1 in [THETA_MIN, pi - THETA_MIN]
FOLD_MARGIN = 0.03        # [rad] extra distance from the fold guard
EDGE_MARGIN = 0.05        # [rad] loops keep this far inside their side
STROKE_SHARE = 0.97       # a stroke spans at most this share of its side (stroke method and feedback oracle)
PH_EPS_TAN = 0.3          # philip_hall sizing keeps eps * |tan th_b| <= this
METHODS = ("stroke", "bracket")
SIZINGS = ("exact", "philip_hall")


@dataclass(frozen=True)
class Primitive:
    """Follow one field: FREE (b2) to ``theta1``, or a contact mode (b1 / g2 / g3)
    until theta1 = ``theta1`` and delta = ``delta`` (consistent on the leaf)."""

    mode: Mode
    theta1: float
    delta: float | None = None


@dataclass
class Plan:
    primitives: list[Primitive] = field(default_factory=list)
    method: str = "stroke"

    @property
    def mode_switches(self) -> int:
        modes = [p.mode for p in self.primitives]
        return sum(1 for a, b in zip(modes, modes[1:]) if a != b)

    def __len__(self) -> int:
        return len(self.primitives)

    def controls(self, theta1_start: float) -> list[tuple[Mode, float, float]]:
        """The plan in the paper's notation: (mode, u1, duration) with u1 = +-1 rad/s
        (every field has a unit theta1 component), e.g. FREE (b2), then contact (b1)."""
        out, th = [], theta1_start
        for prim in self.primitives:
            d = prim.theta1 - th
            out.append((prim.mode, 1.0 if d >= 0 else -1.0, abs(d)))
            th = prim.theta1
        return out


def sec_tan_log(th: float) -> float:
    """F(theta) = ln|sec th + tan th| (antiderivative of sec)."""
    return math.log(abs(1.0 / math.cos(th) + math.tan(th)))


class KinematicPlanner:
    """Plans from a state on S1 to goal slider positions; theta1 at the end is free."""

    def __init__(self, model: RobotModel, method: str = "stroke", sizing: str = "exact"):
        if method not in METHODS:
            raise ValueError(f"method={method!r} is not valid; choose one of {list(METHODS)}")
        if sizing not in SIZINGS:
            raise ValueError(f"sizing={sizing!r} is not valid; choose one of {list(SIZINGS)}")
        self.model = model
        self.method = method
        self.sizing = sizing
        f_lo, f_hi = model.fold_limits()
        self.sides = ((THETA_MIN, f_lo - FOLD_MARGIN), (f_hi + FOLD_MARGIN, math.pi - THETA_MIN))
        if self.sides[0][1] - self.sides[0][0] < 0.2:
            raise ValueError("fold_guard leaves no room for contact strokes")
        self.l = model.params.l
        self.r = model.params.foot_radius

    # ----------------------------------------------------------- leaf geometry
    def U(self, th: float) -> float:
        return -2.0 * self.l * math.cos(th) + self.r * th

    def U_inv(self, u: float, lo: float, hi: float) -> float:
        """theta in [lo, hi] with U(theta) = u (clamped), by safeguarded Newton."""
        if u <= self.U(lo):
            return lo
        if u >= self.U(hi):
            return hi
        a, b = lo, hi
        th = 0.5 * (lo + hi)
        for _ in range(60):
            f = self.U(th) - u
            if abs(f) < 1e-14:
                break
            if f > 0:
                b = th
            else:
                a = th
            step = f / (2.0 * self.l * math.sin(th) + self.r)
            th_new = th - step
            th = th_new if a < th_new < b else 0.5 * (a + b)
        return th

    def span(self, side: tuple[float, float]) -> float:
        """Change of delta along a whole side (lo, hi): U(hi) - U(lo)."""
        return self.U(side[1]) - self.U(side[0])

    def side_of(self, th: float) -> tuple[float, float] | None:
        for lo, hi in self.sides:
            if lo - 1e-9 <= th <= hi + 1e-9:
                return lo, hi
        return None

    def nearest_side(self, th: float) -> tuple[float, float]:
        return min(self.sides, key=lambda s: 0.0 if s[0] <= th <= s[1] else min(abs(th - s[0]), abs(th - s[1])))

    # ---------------------------------------------------------------- segments
    def segments(self, state: Mapping[str, float], goal: Mapping[str, float]) -> list[list[tuple[Mode, float]]]:
        """Candidate segment orders for a goal."""
        name = self.model.name
        if name == "R1":
            return [[(Mode.LOCOMOTION, goal["xi"] - state["xi"])]]
        if name == "R2":
            return [[(Mode.MANIPULATION, -(goal["alpha"] - state["alpha"]))]]
        loco = (Mode.LOCOMOTION, goal["xi"] - state["xi"])
        manip = (Mode.MANIPULATION, -(goal["alpha"] - state["alpha"]))
        return [[loco, manip], [manip, loco]]

    # -------------------------------------------------------------------- plan
    def plan(self, state: Mapping[str, float], goal: Mapping[str, float],
             in_contact: bool = True) -> Plan:
        """Plan from ``state`` (xi, alpha, theta1; the foot on S1 if ``in_contact``,
        else above theta1's S1 point) to the goal slider positions."""
        th = float(state["theta1"])
        delta = float(state.get("xi", 0.0)) - float(state.get("alpha", 0.0))
        best: Plan | None = None
        for segs in self.segments(state, goal):
            segs = [(m, d) for m, d in segs if abs(d) > 1e-12]
            if self.method == "stroke":
                prims = self._strokes(th, delta, segs, in_contact)
            else:
                prims = self._brackets(th, delta, segs)
            cand = Plan(prims, self.method)
            if best is None or self._cost(cand, th) < self._cost(best, th):
                best = cand
        return best

    def _cost(self, plan: Plan, th0: float) -> tuple[int, float]:
        travel, th = 0.0, th0
        for p in plan.primitives:
            travel += abs(p.theta1 - th)
            th = p.theta1
        return plan.mode_switches, travel

    def _strokes(self, th: float, delta: float, segs: list[tuple[Mode, float]],
                 in_contact: bool) -> list[Primitive]:
        cap = STROKE_SHARE * min(self.span(side) for side in self.sides)
        pieces: list[tuple[Mode, float]] = []
        for mode, d in segs:                 # a segment longer than a side: n strokes
            n = max(1, math.ceil(abs(d) / cap))
            pieces.extend([(mode, d / n)] * n)
        prims: list[Primitive] = []
        th0 = th
        side = self.side_of(th) if in_contact else None
        i = 0
        while i < len(pieces):
            run, cum = self._contact_period(pieces[i:], cap)
            u_now = self.U(th)
            if side is not None and all(self.U(side[0]) <= u_now + c <= self.U(side[1]) for c in cum):
                lo, hi = side                                # direct: no swing needed
                u0 = u_now
            else:
                lo, hi = self.nearest_side(th)
                mid = 0.5 * (max(cum) + min(cum))
                th_s = self.U_inv(0.5 * (self.U(lo) + self.U(hi)) - mid, lo, hi)  # centred period
                prims.append(Primitive(Mode.FREE, th_s))
                u0 = self.U(th_s)
            for (mode, _), c in zip(run, cum[1:]):
                prims.append(Primitive(mode, self.U_inv(u0 + c, lo, hi)))
            th = prims[-1].theta1
            side = (lo, hi)
            i += len(run)
        return self._fix_deltas(prims, delta, th0)

    def _contact_period(self, pieces: list[tuple[Mode, float]], cap: float
                        ) -> tuple[list[tuple[Mode, float]], list[float]]:
        """The longest run of pieces whose cumulative delta spans at most ``cap``."""
        run, cum = [pieces[0]], [0.0, pieces[0][1]]
        for mode, d in pieces[1:]:
            c = cum[-1] + d
            if max(max(cum), c) - min(min(cum), c) > cap:
                break
            run.append((mode, d))
            cum.append(c)
        return run, cum

    def _fix_deltas(self, prims: list[Primitive], delta_start: float, th_start: float) -> list[Primitive]:
        """Give every contact primitive its exact delta target by following the legs."""
        out, delta, th = [], delta_start, th_start
        for p in prims:
            if p.mode == Mode.FREE:
                out.append(p)
            else:
                delta += self.U(p.theta1) - self.U(th)
                out.append(Primitive(p.mode, p.theta1, delta))
            th = p.theta1
        return out

    # ----------------------------------------------------------------- bracket
    def _brackets(self, th: float, delta: float, segs: list[tuple[Mode, float]]) -> list[Primitive]:
        prims: list[Primitive] = []
        th0 = th
        lo, hi = self.nearest_side(th)
        s = -1.0 if hi < 0.5 * math.pi else 1.0           # excursion away from pi/2
        l = self.l
        if self.sizing == "exact":
            th_b = hi if s < 0 else lo                     # base next to the fold: longest loops
            eps_max = 0.5 * (hi - lo) - EDGE_MARGIN         # touch-down drift must not leave the side
        else:
            # the second-order loop errs by ~eps |tan th_b| relative: base mid-side,
            # eps small enough that re-planning contracts the error
            th_b = 0.5 * (lo + hi)
            eps_max = min(0.5 * (th_b - lo if s < 0 else hi - th_b), PH_EPS_TAN / abs(math.tan(th_b)))
        if abs(th - th_b) > 1e-12:
            prims.append(Primitive(Mode.FREE, th_b))      # the h2 = d theta1 leg (field b2)
        for mode, d in segs:
            if self.sizing == "exact":
                cap = self.loop_gain(th_b, eps_max, s)
                n = max(1, math.ceil(abs(d) / (0.98 * cap)))
                eps = self._solve_eps(abs(d) / n, th_b, eps_max, s)
                free_first = d * math.cos(th_b) > 0.0
            else:
                dth = th_b - th
                if abs(dth) > 1e-9:   # ERRATA: h3 = d/(2 l dth) [F(th_f) - F(th_i)]
                    h = d / (2.0 * l * dth) * (sec_tan_log(th_b) - sec_tan_log(th))
                else:                 # ERRATA: h3 = d / (2 l cos th) for d theta1 = 0
                    h = d / (2.0 * l * math.cos(th_b))
                n = max(1, math.ceil(abs(h) / eps_max ** 2))
                eps = math.sqrt(abs(h) / n)
                free_first = h > 0.0
                th = th_b
            a, b = th_b + s * eps, th_b + 2.0 * s * eps
            if free_first:
                legs = [(Mode.FREE, a), (mode, b), (Mode.FREE, a), (mode, th_b)]
            else:
                legs = [(mode, a), (Mode.FREE, b), (mode, a), (Mode.FREE, th_b)]
            for _ in range(n):
                prims.extend(Primitive(m, t) for m, t in legs)
        return self._fix_deltas(prims, delta, th0)

    def loop_gain(self, th_b: float, eps: float, s: float) -> float:
        """|delta| moved by one loop: 8 l sin^2(eps/2) |cos(th_b + s eps)| (ERRATA)."""
        return 8.0 * self.l * math.sin(0.5 * eps) ** 2 * abs(math.cos(th_b + s * eps))

    def _solve_eps(self, d: float, th_b: float, eps_max: float, s: float) -> float:
        a, b = 0.0, eps_max
        for _ in range(100):
            m = 0.5 * (a + b)
            if self.loop_gain(th_b, m, s) < d:
                a = m
            else:
                b = m
        return 0.5 * (a + b)

    # -------------------------------------------------------------- simulation
    def simulate(self, state: Mapping[str, float], plan: Plan) -> dict[str, float]:
        """Exact kinematics of a plan (flows of the fields; the theta1 targets
        define the durations). Returns the final xi, alpha, theta1."""
        xi = float(state.get("xi", 0.0))
        alpha = float(state.get("alpha", 0.0))
        th = float(state["theta1"])
        for p in plan.primitives:
            if p.mode != Mode.FREE:
                dd = self.model.delta_change(th, p.theta1)
                sx, sa = self.model.split(p.mode)
                xi += sx * dd
                alpha += sa * dd
            th = p.theta1
        return {"xi": xi, "alpha": alpha, "theta1": th}
