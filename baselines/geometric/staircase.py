"""The reduction property, constructively: :class:`Staircase` turns a free path into
transit and transfer leaves (connectors in a tube around the path, greedy farthest
waypoint, backtracking), :func:`merge` joins leaves of one family."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from baselines.geometric.config import (
    CANDIDATES,
    COARSE_SAMPLES,
    DENSE_STEP,
    MAX_CONNECTS,
    SCAN_STRIDE,
    TABLE_DTH,
    TABLE_DX,
    TUBE,
)
from baselines.geometric.cspace import CSpace, Leg, leaf_u, leg_samples
from baselines.planner import STROKE_SHARE, KinematicPlanner
from lm_envs.robot import Mode


# ------------------------------------------------------------------ staircase
class Staircase:
    """Connectors and the greedy reduction of a path into leaves (module docstring).

    Args:
        cspace: the configuration space (robot, circles, margin).
        planner: the kinematic planner whose leaf geometry (U, sides) the leaves use.
    """

    def __init__(self, cspace: CSpace, planner: KinematicPlanner):
        self.cs = cspace
        self.P = planner
        self.model = cspace.model
        grid = [np.linspace(lo, hi, 400) for lo, hi in planner.sides]
        self._tables = [(g, np.array([planner.U(t) for t in g])) for g in grid]
        self._starts = np.concatenate([np.linspace(lo, hi, CANDIDATES) for lo, hi in planner.sides])
        self._tube: np.ndarray | None = None
        self._table: tuple | None = None
        self._tube_radius = TUBE
        self._span = (0, 0)

    # ---------------------------------------------------------------- legs
    def leg_free(self, leg: Leg, step: float = DENSE_STEP) -> bool:
        """Dense check of one leaf: every sample keeps the margin (and lies in the
        path's tube while :meth:`reduce` runs)."""
        xi, th = self.samples(leg, step)
        return bool(np.all(self.cs.clearance(xi, th) > self.cs.margin) and np.all(self._in_tube(xi, th)))

    def _in_tube(self, xi: np.ndarray, th: np.ndarray) -> np.ndarray:
        """Whether points (xi, theta1) lie within the tube radius of a waypoint of the
        connection's stretch of the path (xi and theta1 in m and rad; alpha does not
        move the arm). All True without a tube."""
        if self._tube is None:
            return np.ones(np.shape(xi), bool)
        i, j = self._span
        tube = self._tube[i:j + 1]
        d = (xi[..., None] - tube[:, 0]) ** 2 + (th[..., None] - tube[:, 1]) ** 2
        return d.min(axis=-1) <= self._tube_radius ** 2

    def samples(self, leg: Leg, step: float) -> tuple[np.ndarray, np.ndarray]:
        """(xi, theta1) along a leaf, theta1 every ``step`` at most."""
        xi, _, th = leg_samples(self.model, leg, step)
        return xi, th

    def transfer(self, mode: Mode, c: tuple[float, float, float], th_to: float) -> Leg:
        """The transfer leaf of ``mode`` from configuration c to theta1 = th_to."""
        xi, alpha, th = c
        dd = self.P.U(th_to) - self.P.U(th)
        sx, sa = self.model.split(mode)
        return Leg(mode, c, (xi + sx * dd, alpha + sa * dd, th_to))

    # ----------------------------------------------------------- connectors
    def stroke(self, c: tuple[float, float, float], mode: Mode, d: float,
               side: tuple[float, float] | None = None) -> list[Leg] | None:
        """Transit (if needed) to a stroke start, then one transfer of ``mode`` that
        changes delta by d; the start with the shortest transit whose leaves are free,
        on ``side`` (default: the side of c; swings do not cross the fold)."""
        xi, alpha, th = c
        cands = np.concatenate([[th], self._starts])
        ends = np.full(cands.shape, np.nan)
        side = side or self.P.nearest_side(th)       # a swing does not cross the fold
        for (g, u), sd in zip(self._tables, self.P.sides):
            if sd != side:
                continue
            inside = (cands >= g[0] - 1e-12) & (cands <= g[-1] + 1e-12)
            ua = np.interp(cands, g, u) + d
            ok = inside & (ua >= u[0]) & (ua <= u[-1])
            ends = np.where(ok, np.interp(ua, u, g), ends)
        keep = np.isfinite(ends)
        cands, ends = cands[keep], ends[keep]
        if not len(cands):
            return None
        order = np.argsort(np.abs(cands - th), kind="stable")
        cands, ends = cands[order], ends[order]
        coarse = self._coarse_free(xi, th, cands, ends, mode)
        for a in cands[coarse]:
            lo, hi = self.P.side_of(float(a))
            b = self.P.U_inv(self.P.U(float(a)) + d, lo, hi)
            legs = [] if abs(a - th) < 1e-12 else [Leg(Mode.FREE, c, (xi, alpha, float(a)))]
            legs.append(self.transfer(mode, (xi, alpha, float(a)), b))
            if all(self.leg_free(leg) for leg in legs):
                return legs
        return None

    def _coarse_free(self, xi: float, th: float, starts: np.ndarray, ends: np.ndarray, mode: Mode) -> np.ndarray:
        """Screen stroke starts with COARSE_SAMPLES per leaf on the clearance table (the
        dense check follows)."""
        k = np.linspace(0.0, 1.0, COARSE_SAMPLES)[None, :]
        tr = th + (starts[:, None] - th) * k
        xs = np.full(tr.shape, xi)
        ok = np.all(self._table_free(xs, tr) & self._in_tube(xs, tr), axis=1)
        tf = starts[:, None] + (ends - starts)[:, None] * k
        sx, _ = self.model.split(mode)
        u = leaf_u(self.model, tf)
        xf = xi + sx * (u - u[:, :1])
        ok &= np.all(self._table_free(xf, tf) & self._in_tube(xf, tf), axis=1)
        return ok

    def build_table(self, x_lo: float, x_hi: float) -> None:
        """Tabulate the clearance over shoulder x in [x_lo, x_hi] (TABLE_DX) and theta1
        (TABLE_DTH) for the screening, at the cell centres: optimistic by at most half
        a cell's arm-point move (|d xi| + 2 l |d theta1|) / 2; the dense check of the
        chosen leaves is exact."""
        lo, hi = self.cs.theta_range
        xs = np.arange(x_lo, x_hi + TABLE_DX, TABLE_DX) if self.model.has_base else np.array([0.0])
        th = np.arange(lo, hi + TABLE_DTH, TABLE_DTH)
        self._table = (xs[0], th[0], self.cs.clearance(xs[None, :], th[:, None]) > self.cs.margin)

    def _table_free(self, xi: np.ndarray, th: np.ndarray) -> np.ndarray:
        if self._table is None:
            return self.cs.clearance(xi, th) > self.cs.margin
        x0, t0, free = self._table
        u = (th - t0) / TABLE_DTH
        lo = np.clip(np.floor(u).astype(int), 0, free.shape[0] - 1)
        hi = np.clip(lo + 1, 0, free.shape[0] - 1)
        j = np.clip(np.rint((xi - x0) / TABLE_DX).astype(int), 0, free.shape[1] - 1) if free.shape[1] > 1 else 0
        inside = (xi >= x0 - 0.5 * TABLE_DX) & (xi <= x0 + (free.shape[1] - 0.5) * TABLE_DX) | (free.shape[1] == 1)
        return (free[lo, j] | free[hi, j]) & inside        # optimistic between two rows: the dense check decides

    def _close(self, end: tuple[float, float, float], target: tuple[float, float, float],
               legs: list[Leg]) -> list[Leg] | None:
        """In a tube: a connector ends within the tube radius of its target; else a
        transit to the target's theta1 (if free) closes it, or it is rejected."""
        x, a, th = end
        if (x - target[0]) ** 2 + (th - target[2]) ** 2 <= self._tube_radius ** 2:
            return legs
        if abs(x - target[0]) > self._tube_radius:
            return None
        leg = Leg(Mode.FREE, end, (x, a, target[2]))
        return legs + [leg] if self.leg_free(leg) else None

    def segments(self, c: tuple[float, float, float], target: tuple[float, float, float]
                 ) -> list[list[tuple[Mode, float]]]:
        """Orders of (contact mode, change of delta) that take c's sliders to target's."""
        dx, da = target[0] - c[0], target[1] - c[1]
        name = self.model.name
        if name == "R1":
            return [[(Mode.LOCOMOTION, dx)]]
        if name == "R2":
            return [[(Mode.MANIPULATION, -da)]]
        loco, manip = (Mode.LOCOMOTION, dx), (Mode.MANIPULATION, -da)
        return [[loco, manip], [manip, loco]]

    def connect(self, c: tuple[float, float, float], target: tuple[float, float, float],
                side: tuple[float, float] | None = None) -> list[Leg] | None:
        """Leaves from c to target's slider positions (theta1 free), fewest first;
        ``side``: the strokes' side (None: either)."""
        best = None
        for order in self.segments(c, target):
            legs, cur = [], c
            for mode, d in order:
                if abs(d) < 1e-12:
                    continue
                n = max(1, math.ceil(abs(d) / (STROKE_SHARE * self.P.span(self.P.nearest_side(cur[2])))))
                for _ in range(n):                  # longer than a stroke: n equal strokes
                    part = self.stroke(cur, mode, d / n, side)
                    if part is None:
                        legs = None
                        break
                    legs += part
                    cur = part[-1].end
                if legs is None:
                    break
            if legs is not None and self._tube is not None:
                legs = self._close(legs[-1].end if legs else c, target, legs)
            if legs is not None and (best is None or len(legs) < len(best)):
                best = legs
        return best

    # -------------------------------------------------------------- the path
    def reduce(self, start: tuple[float, float, float], points: Sequence[tuple[float, float, float]],
               budget: int = MAX_CONNECTS) -> list[Leg] | None:
        """:meth:`reduce_in` without a tube first (fewest leaves), then in the tube;
        ``budget``: connector attempts of each."""
        xs = [p[0] for p in points] + [start[0]]
        self.build_table(min(xs) - 2.0 * self.model.params.l, max(xs) + 2.0 * self.model.params.l)
        for tube in (None, TUBE):
            legs = self.reduce_in(start, points, tube, budget)
            if legs is not None:
                return legs
        return None

    def reduce_in(self, start: tuple[float, float, float], points: Sequence[tuple[float, float, float]],
                  tube: float | None, budget: int = MAX_CONNECTS) -> list[Leg] | None:
        """Greedy reduction with backtracking: from the current configuration, connect
        to the farthest waypoint a connector reaches inside the tube of radius TUBE
        around the path (Prop. 1's tube: the leaves follow the path's way around the
        obstacles); at a dead end, step back and take a nearer waypoint. None when
        every choice is exhausted (or after ``budget`` connector attempts).
        ``tube``: its radius, or None for no tube."""
        self._tube = None if tube is None else np.array([(p[0], p[2]) for p in points])
        self._tube_radius = tube
        stack: list[tuple[int, tuple, list[Leg], int]] = [(0, start, [], len(points))]   # (i, config, legs, next j bound)
        self._tries = 0
        while stack:
            i, cur, legs, bound = stack.pop()
            if i == len(points) - 1:
                return merge(legs)
            found = self._farthest(i, cur, points, bound)
            if found is None:
                continue
            j, part = found
            stack.append((i, cur, legs, j))                       # where to resume if this leads nowhere
            stack.append((j, part[-1].end if part else cur, legs + part, len(points)))
            if self._tries > budget:
                return None
        return None


    def _farthest(self, i: int, cur: tuple, points: Sequence[tuple], bound: int) -> tuple[int, list[Leg]] | None:
        """(j, connector) for the farthest waypoint j < bound after i that a connector
        reaches: waypoints are tried every SCAN_STRIDE from the far end, then the ones
        between the first hit and the last miss (the farthest of those that connect)."""
        def attempt(j: int) -> list[Leg] | None:
            t = points[j]
            self._tries += 1
            self._span = (i, j)
            return self.connect(cur, t)

        coarse = list(range(bound - 1, i, -SCAN_STRIDE))
        for n, j in enumerate(coarse):
            part = attempt(j)
            if part is None:
                continue
            upper = coarse[n - 1] if n else j + 1
            for k in range(upper - 1, j, -1):       # the farthest between this hit and the miss before it
                finer = attempt(k)
                if finer is not None:
                    return k, finer
            return j, part
        for j in range(min(bound - 1, coarse[-1] - 1 if coarse else i), i, -1):
            part = attempt(j)
            if part is not None:
                return j, part
        return None


def merge(legs: Sequence[Leg]) -> list[Leg]:
    """Consecutive leaves of one family as one: transits at the same sliders, transfers
    of one mode (contiguous, so on one leaf). A merged leaf sweeps a subset of the
    union of the leaves it replaces, so it stays collision-free."""
    out: list[Leg] = []
    for leg in legs:
        if out and out[-1].mode == leg.mode and out[-1].end == leg.start:
            out[-1] = Leg(leg.mode, out[-1].start, leg.end)
            if leg.mode == Mode.FREE and abs(out[-1].end[2] - out[-1].start[2]) < 1e-12:
                out.pop()
            continue
        out.append(leg)
    return out
