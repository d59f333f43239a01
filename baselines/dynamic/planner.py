""":class:`DynamicPlanner`: strokes and swings chosen for time (each mode's share of the
goal, placements, swings, R3's coasting stroke) into a :class:`DynamicPlan`."""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from baselines.dynamic.config import (
    AIR_SETTLE,
    ESTIMATE_POINTS,
    MIN_STROKE,
    PLACE_MARGIN,
    PLACEMENTS,
    SWING_SETTLE,
)
from baselines.dynamic.leaf import LeafTable, _side, s_per_delta, travel_of
from baselines.dynamic.swing import SwingPath
from baselines.planner import KinematicPlanner
from lm_envs.robot import Mode, RobotModel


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
