"""The geometric planner of paper Sec. 3: a collision-free path in S1 ∩ cl(S0), turned
into transit and transfer leaves by the reduction property (Prop. 1).

Configuration space. On S1 ∩ cl(S0) the arm has the S1 shape (theta2 = -2 theta1,
the foot on its surface) or hovers just above it, so a configuration is
``q = (xi, theta1)`` for R1, ``(alpha, theta1)`` for R2 and ``(xi, alpha, theta1)``
for R3 (:class:`CSpace`). The circles collide with the links and the foot only,
never with the platform, so whether q is free depends on the shoulder position
and theta1 alone: R2's C-obstacles are bands of theta1, R3's are cylinders along
alpha. A configuration is valid when the arm on S1, and the arm lifted to the FREE
clearance, keep ``PLAN_MARGIN`` from every circle, with theta1 inside the edge
guard (the corrected C_free of ERRATA: 0 < theta1 < pi, foot above the line).

The two foliations (Sec. 3.2). A *transit* leaf keeps xi and alpha and moves
theta1 (a swing in FREE). A *transfer* leaf keeps the contact point: delta =
xi - alpha moves with U(theta1) = -2 l cos theta1 + r theta1 (RobotModel.delta_change),
split between xi and alpha by the mode (RobotModel.split: LOCOMOTION moves xi,
MANIPULATION alpha, LOCO_MANIP both), and only where a contact stroke may go (one
side of the fold, inside the edge guard: KinematicPlanner.sides).

The planner (:class:`GeometricPlanner`):

1. OMPL (RRTConnect, then its path simplifier) searches the valid configurations
   from the start to the goal's slider positions (:func:`search`).
2. The reduction property, constructively (:func:`staircase`): from the current
   configuration, the farthest waypoint of the path that one *connector* reaches is
   taken next. A connector realises a change of the sliders by, per contact mode
   that must move, a transit to a stroke start theta_a (possibly none) and one
   transfer from theta_a to theta_b; both legs are checked densely
   (``DENSE_STEP``). Near the path these connectors stay in the free tube around it,
   which is what Prop. 1 asserts exists; the greedy choice of the farthest waypoint
   is what keeps the number of leaves (mode switches) small.
3. Consecutive leaves of one family are merged (two transits at the same sliders,
   two transfers of one mode on the same leaf): the plan alternates families.

The plan is a :class:`baselines.planner.Plan` (FREE primitives for transit leaves,
contact primitives with delta targets for transfer leaves), executed by the shared
:class:`baselines.executor.Executor` with its FREE legs at the clearance height,
and re-planned from the measured state as every kinematic plan is.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from baselines.planner import STROKE_SHARE, KinematicPlanner, Plan, Primitive
from lm_envs.obstacles import (FOLD_SWING_MARGIN, arm_clearance, clearance_at, grid_path, hover_clearance,
                               in_swing_band)
from lm_envs.robot import Mode, RobotModel

PLAN_MARGIN = 0.03        # [m] clearance every planned configuration keeps (the executor's tracking error)
BACKOUT_STEP = 0.005      # [rad] resolution of the walk out of the margin (GeometricPlanner._nearest_valid)
SEARCH_TIME = 0.25        # [s] OMPL time limit per search
WAYPOINT_STEP = 0.05      # spacing of the path's waypoints (C-space units: m and rad)
DENSE_STEP = 0.005        # [rad] theta1 spacing of the dense collision checks of a leaf
COARSE_SAMPLES = 16       # samples per leaf when screening stroke starts
TABLE_DX, TABLE_DTH = 0.02, 0.01   # [m], [rad] cells of the clearance table the screening reads
CANDIDATES = 40           # stroke-start theta1 candidates per side
TUBE = 0.25               # radius of the tube around the path the leaves keep to (m and rad)
SCAN_STRIDE = 8           # waypoints skipped per coarse connection attempt
MAX_CONNECTS = 400        # connector attempts before a reduction gives up
GOAL_STATES = 12          # goal configurations given to OMPL (the goal leaves theta1 free)
MOTION_RESOLUTION = 0.003  # OMPL's motion-check step, as a fraction of the space's extent

COORDS = {"R1": ("xi", "theta1"), "R2": ("alpha", "theta1"), "R3": ("xi", "alpha", "theta1")}


@dataclass(frozen=True)
class Leg:
    """One leaf of a plan: a transit (mode FREE: theta1 moves, xi and alpha stay) or a
    transfer (a contact mode: delta moves with U(theta1), split by the mode).
    ``start`` and ``end`` are (xi, alpha, theta1)."""

    mode: Mode
    start: tuple[float, float, float]
    end: tuple[float, float, float]


@dataclass
class GeometricPlan(Plan):
    """A :class:`Plan` with its leaves, the OMPL path it follows (C-space
    coordinates of :data:`COORDS`) and the planning time [s]."""

    legs: list[Leg] = field(default_factory=list)
    path: list[tuple[float, ...]] = field(default_factory=list)
    plan_time: float = 0.0
    solved: bool = True
    fallback: bool = False     # the grid path was reduced (OMPL's could not be)


class CSpace:
    """S1 ∩ cl(S0) of one robot among circles: coordinates, validity, C-obstacles.

    Args:
        model: the robot model.
        circles: obstacle circles (x, y, r) [m].
        margin: clearance [m] a valid configuration keeps from every circle.
    """

    def __init__(self, model: RobotModel, circles: Sequence[tuple[float, float, float]],
                 margin: float = PLAN_MARGIN):
        self.model = model
        self.circles = tuple(tuple(float(v) for v in c) for c in circles)
        self.margin = float(margin)
        self.coords = COORDS[model.name]
        # the search runs where the circles are: R3's C-obstacle is a cylinder along
        # alpha (the platform never touches them), so its path is found in (xi, theta1)
        # and lifted to (xi, alpha, theta1) with alpha spread along it (lift)
        self.search_coords = tuple(c for c in self.coords if not (c == "alpha" and model.has_base))
        p = model.params
        self.theta_range = (p.edge_guard, math.pi - p.edge_guard)
        f_lo, f_hi = model.fold_limits()
        self._fold = (f_lo - FOLD_SWING_MARGIN, f_hi + FOLD_SWING_MARGIN)   # in_swing_band's
        self._lift = p.clearance

    def lift(self, path: Sequence[Sequence[float]], alpha0: float, alpha1: float) -> list[tuple[float, ...]]:
        """A path in ``search_coords`` as C-space coordinates: alpha from alpha0 to
        alpha1 in proportion to the path's length (R3; other robots: unchanged)."""
        if self.search_coords == self.coords:
            return [tuple(q) for q in path]
        seg = [math.dist(a, b) for a, b in zip(path, path[1:])]
        total = sum(seg) or 1.0
        out, run = [], 0.0
        for k, q in enumerate(path):
            run += seg[k - 1] if k else 0.0
            d = dict(zip(self.search_coords, q), alpha=alpha0 + (alpha1 - alpha0) * run / total)
            out.append(tuple(d[c] for c in self.coords))
        return out

    def config(self, q: Sequence[float]) -> tuple[float, float, float]:
        """(xi, alpha, theta1) of C-space coordinates q."""
        d = dict(zip(self.coords, q))
        return float(d.get("xi", 0.0)), float(d.get("alpha", 0.0)), float(d["theta1"])

    def coordinates(self, xi: float, alpha: float, th1: float) -> tuple[float, ...]:
        d = {"xi": xi, "alpha": alpha, "theta1": th1}
        return tuple(d[c] for c in self.coords)

    def clearance(self, xi, th1) -> np.ndarray:
        """lm_envs.obstacles.hover_clearance (the arm on S1 and lifted straight up from
        there to half and the full FREE clearance) at shoulder xi and theta1 of the S1
        point (arrays broadcast); -inf in the widened fold band and where lifting turns
        theta1 into it (lm_envs.obstacles.in_swing_band: no stroke or swing goes there)."""
        th1 = np.asarray(th1, float)
        return np.where(in_swing_band(self.model, th1), -np.inf, hover_clearance(self.model, xi, th1, self.circles))

    def valid(self, xi: float, th1: float) -> bool:
        """One configuration (plain floats: OMPL's state validity checker)."""
        lo, hi = self.theta_range
        f_lo, f_hi = self._fold
        if not lo <= th1 <= hi or f_lo < th1 < f_hi:
            return False
        m = self.model
        if self.circles and clearance_at(m, xi, th1, -2.0 * th1, self.circles) <= self.margin:
            return False
        x = 2.0 * m.params.l * math.cos(th1)
        for h in (0.5 * self._lift, self._lift):
            a, b = m.foot_ik(x, h, behind=th1 > 0.5 * math.pi)
            if f_lo < a < f_hi or (self.circles and clearance_at(m, xi, a, b, self.circles) <= self.margin):
                return False
        return True

    def obstacle_region(self, xi: np.ndarray, th1: np.ndarray) -> np.ndarray:
        """C-obstacle on a grid: True where the arm on S1 at (xi, theta1) overlaps a
        circle (no margin). xi, th1 broadcast (e.g. xi[None, :], th1[:, None])."""
        th1 = np.asarray(th1, float)
        return arm_clearance(self.model, xi, th1, -2.0 * th1, self.circles) < 0.0


def point_cobstacle(model: RobotModel, px: float, py: float, th1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The C-obstacle of a point (px, py), py > 0, on S1, in closed form: the shoulder
    positions xi at which link 1 or link 2 passes through the point, per theta1
    (NaN where that link cannot reach it). Link 1 from (xi, 0) at angle theta1:
    xi = px - py / tan theta1 with py / sin theta1 <= l. Link 2 from the foot
    (xi + 2 l cos theta1, 0) at angle pi - theta1: xi = px - 2 l cos theta1 + py / tan theta1."""
    th1 = np.asarray(th1, float)
    l = model.params.l
    reach = py / np.sin(th1) <= l
    x1 = np.where(reach, px - py / np.tan(th1), np.nan)
    x2 = np.where(reach, px - 2.0 * l * np.cos(th1) + py / np.tan(th1), np.nan)
    return x1, x2


def leaf_u(model: RobotModel, th1: np.ndarray) -> np.ndarray:
    """U(theta1) = -2 l cos theta1 + r theta1, vectorised: delta = U + const on a
    transfer leaf (RobotModel.delta_change is U(to) - U(from))."""
    p = model.params
    return -2.0 * p.l * np.cos(th1) + p.foot_radius * th1


def leg_samples(model: RobotModel, leg: Leg, step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(xi, alpha, theta1) along a leaf, theta1 every ``step`` at most (transit: the
    sliders stay; transfer: delta follows U, split by the mode)."""
    (x0, a0, t0), (_, _, t1) = leg.start, leg.end
    n = max(2, math.ceil(abs(t1 - t0) / step) + 1)
    th = np.linspace(t0, t1, n)
    if leg.mode == Mode.FREE:
        return np.full(n, x0), np.full(n, a0), th
    sx, sa = model.split(leg.mode)
    du = leaf_u(model, th) - leaf_u(model, th[:1])
    return x0 + sx * du, a0 + sa * du, th


# ---------------------------------------------------------------------- search
def search(cspace: CSpace, start: Sequence[float], goals: Sequence[Sequence[float]],
           time_limit: float = SEARCH_TIME, seed: int = 0) -> list[tuple[float, ...]]:
    """A collision-free path in the ``search_coords`` of ``cspace`` from start to any
    of ``goals`` (given in those coordinates; OMPL RRTConnect on ``GoalStates``, plus
    its path simplifier); [] if none was found in ``time_limit``."""
    from lm_envs.extras import require

    ompl_base = require("ompl.base", "plan", "the geometric planner")
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) + 1)            # OMPL's seed must be > 0
    coords = cspace.search_coords
    dim = len(coords)
    space = ompl_base.RealVectorStateSpace(dim)
    bounds = ompl_base.RealVectorBounds(dim)
    for i, name in enumerate(coords):
        if name == "theta1":
            lo, hi = cspace.theta_range
        else:
            lo = min(start[i], goals[0][i]) - 2.0 * cspace.model.params.l
            hi = max(start[i], goals[0][i]) + 2.0 * cspace.model.params.l
        bounds.setLow(i, lo)
        bounds.setHigh(i, hi)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    i_xi = coords.index("xi") if "xi" in coords else None
    i_th = dim - 1

    def valid(s) -> bool:
        return cspace.valid(s[i_xi] if i_xi is not None else 0.0, s[i_th])

    ss.setStateValidityChecker(valid)
    ss.getSpaceInformation().setStateValidityCheckingResolution(MOTION_RESOLUTION)
    si = ss.getSpaceInformation()
    a = space.allocState()
    for i in range(dim):
        a[i] = float(start[i])
    ss.setStartState(a)
    targets = ompl_base.GoalStates(si)
    for g in goals:
        b = space.allocState()
        for i in range(dim):
            b[i] = float(g[i])
        targets.addState(b)
    ss.setGoal(targets)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    if not ss.solve(time_limit) or not ss.haveExactSolutionPath():
        return []
    ss.simplifySolution(0.05)
    path = ss.getSolutionPath()
    return [tuple(path.getState(k)[i] for i in range(dim)) for k in range(path.getStateCount())]


def waypoints(path: Sequence[Sequence[float]], step: float = WAYPOINT_STEP) -> list[tuple[float, ...]]:
    """The path resampled so that consecutive points are at most ``step`` apart."""
    out = [tuple(path[0])]
    for a, b in zip(path, path[1:]):
        n = max(1, math.ceil(math.dist(a, b) / step))
        out += [tuple(ai + (bi - ai) * k / n for ai, bi in zip(a, b)) for k in range(1, n + 1)]
    return out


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


# -------------------------------------------------------------------- planner
class GeometricPlanner(KinematicPlanner):
    """Plans among circles (``obstacles``, set before :meth:`plan`) with OMPL and the
    reduction property; same ``plan(state, goal, in_contact)`` as the kinematic
    planners, so the shared executor runs and re-plans it.

    Args:
        model: the robot model.
        margin: clearance [m] every planned configuration keeps (PLAN_MARGIN).
        seed: OMPL's seed (each search adds its count, so re-plans differ).
        time_limit: OMPL's time limit per search [s].
    """

    def __init__(self, model: RobotModel, margin: float = PLAN_MARGIN, seed: int = 0,
                 time_limit: float = SEARCH_TIME):
        super().__init__(model, "stroke")
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"margin must be a clearance >= 0 [m], got {margin!r}")
        self.margin = float(margin)
        self.seed = int(seed)
        self.time_limit = float(time_limit)
        self.obstacles: tuple = ()
        self.searches = 0
        self.failures = 0          # plans that found no leaves (counted for the oracle's report)
        self.fallbacks = 0         # plans that reduced the grid path (OMPL's could not be reduced)
        self.last: GeometricPlan | None = None

    def plan(self, state: Mapping[str, float], goal: Mapping[str, float], in_contact: bool = True) -> GeometricPlan:
        t0 = time.perf_counter()
        cs = CSpace(self.model, self.obstacles, self.margin)
        stairs = Staircase(cs, self)
        start = (float(state.get("xi", 0.0)), float(state.get("alpha", 0.0)), float(state["theta1"]))
        target = (float(goal.get("xi", start[0])), float(goal.get("alpha", start[1])))
        out = GeometricPlan(method="geometric")
        first: list[Leg] = []
        if not cs.valid(start[0], start[2]):        # drifted into the margin: back out first
            back = self._nearest_valid(cs, start)
            if back is not None:
                first, start = [Leg(Mode.FREE, start, back)], back
        path = self._path(cs, start, target)
        legs = self._reduce(stairs, cs, start, path)
        out.fallback = legs is None
        if legs is None:       # OMPL's path crosses the fold band where no stroke follows it
            path = self._grid_path(start, target)
            legs = self._reduce(stairs, cs, start, path)
        if legs is not None:
            legs = merge(first + legs)
        self.fallbacks += out.fallback
        if legs is None:
            out.solved = False
            self.failures += 1
        else:
            out.legs, out.path = legs, path
            out.primitives = self._primitives(legs)
        out.plan_time = time.perf_counter() - t0
        self.last = out
        return out

    def _path(self, cs: CSpace, start: tuple, target: tuple) -> list[tuple[float, ...]]:
        """OMPL's path from the start to the goal's sliders at the free goal theta1
        nearest to the start's; [] if the start is not valid or none is found."""
        pick = [cs.coords.index(c) for c in cs.search_coords]
        goals = [cs.coordinates(target[0], target[1], th) for th in self._goal_theta1(cs, target[0], start[2])]
        if not goals or not cs.valid(start[0], start[2]):
            return []
        self.searches += 1
        q0 = cs.coordinates(*start)
        path = search(cs, [q0[i] for i in pick], [[g[i] for i in pick] for g in goals], self.time_limit,
                      self.seed + self.searches)
        return cs.lift(path, start[1], target[1]) if path else []

    def _reduce(self, stairs: Staircase, cs: CSpace, start: tuple, path: list) -> list[Leg] | None:
        """The path's leaves. R3 first reduces the shoulder's path alone and makes the
        platform's whole move in one place (:meth:`_platform_block`); otherwise alpha
        follows the path."""
        if not path:
            return None
        points = [cs.config(q) for q in waypoints(path)]
        if self.model.has_base and self.model.has_platform:
            legs = stairs.reduce(start, [(x, start[1], t) for x, _, t in points])
            if legs is not None:
                legs = self._platform_block(stairs, start, legs, points[-1][1] - start[1])
                if legs is not None:
                    return legs
        return stairs.reduce(start, points)

    def _platform_block(self, stairs: Staircase, start: tuple, legs: list[Leg], d_alpha: float) -> list[Leg] | None:
        """Insert the manipulation strokes that move alpha by d_alpha into a plan of the
        shoulder alone. The circles never touch the platform, so every leaf stays free
        with alpha shifted; the block goes where its strokes (and, before the end, a
        swing back to the junction's theta1) are free: at the end, at the start, or at
        the first other junction that allows it."""
        if abs(d_alpha) < 1e-12:
            return legs
        stairs._tube = None
        junctions = [len(legs), 0] + list(range(1, len(legs)))
        for k in junctions:
            c = legs[k - 1].end if k else start
            block = stairs.connect(c, (c[0], c[1] + d_alpha, c[2]))
            if block is None:
                continue
            da = block[-1].end[1] - c[1] if block else 0.0      # d_alpha as the strokes realise it
            if k < len(legs) and block:
                back = Leg(Mode.FREE, block[-1].end, (c[0], c[1] + da, c[2]))
                if not stairs.leg_free(back):
                    continue
                block = block + [back]
            shift = [Leg(g.mode, (g.start[0], g.start[1] + da, g.start[2]),
                         (g.end[0], g.end[1] + da, g.end[2])) for g in legs[k:]]
            return merge(legs[:k] + block + shift)
        return None

    def _grid_path(self, start: tuple, target: tuple) -> list[tuple[float, ...]]:
        """The fallback path: lm_envs.obstacles.grid_path (breadth first over cells, with
        locomotion moves only between contact rows), from the exact start to the exact
        goal, alpha (R3) spread evenly along it."""
        cells = grid_path(self.model, self.obstacles, {"xi": start[0], "theta1": start[2]}, {"xi": target[0]})
        if cells is None:
            return []
        n = len(cells)
        pts = [(x, start[1] + (target[1] - start[1]) * k / max(1, n - 1), th) for k, (x, th) in enumerate(cells)]
        pts = [start] + pts[1:-1] + [(target[0], target[1], cells[-1][1])]    # exact ends, at least two
        cs = CSpace(self.model, self.obstacles)
        return [cs.coordinates(*p) for p in pts]

    def _goal_theta1(self, cs: CSpace, xi_goal: float, th_now: float) -> list[float]:
        """Goal theta1 values: GOAL_STATES spread over the free contact theta1 of the
        current side at the goal's shoulder position (the goal fixes the sliders only)."""
        lo, hi = self.nearest_side(th_now)
        th = np.linspace(lo, hi, CANDIDATES)
        th = th[cs.clearance(np.full(th.shape, xi_goal), th) > cs.margin]
        if len(th) > GOAL_STATES:
            th = th[np.linspace(0, len(th) - 1, GOAL_STATES).round().astype(int)]
        return [float(t) for t in th]

    def _nearest_valid(self, cs: CSpace, c: tuple) -> tuple | None:
        """The measured state inside the margin (the physics drifted, or a start next to
        the fold): the nearest valid theta1 at the same sliders that a swing reaches
        without touching a circle (walking from c's theta1 in BACKOUT_STEP steps over
        the collision-free arm, on its side of the fold), which the path then starts from."""
        g = self.model.params.edge_guard
        f_lo, f_hi = self.model.fold_limits()
        lo, hi = (g, f_lo) if c[2] < 0.5 * math.pi else (f_hi, math.pi - g)     # never across the fold
        best = None
        for sign in (1.0, -1.0):
            th = c[2] + sign * np.arange(0.0, math.pi, BACKOUT_STEP)
            th = th[(th >= lo) & (th <= hi)]
            if not len(th):
                continue
            touching = arm_clearance(self.model, c[0], th, -2.0 * th, cs.circles) <= 0.0
            reach = th[:int(np.argmax(touching))] if touching.any() else th
            ok = np.nonzero(cs.clearance(np.full(reach.shape, c[0]), reach) > cs.margin)[0]
            if len(ok) and (best is None or abs(reach[ok[0]] - c[2]) < abs(best - c[2])):
                best = float(reach[ok[0]])
        return None if best is None else (c[0], c[1], best)

    def _primitives(self, legs: Sequence[Leg]) -> list[Primitive]:
        out = []
        for leg in legs:
            xi, alpha, th = leg.end
            out.append(Primitive(leg.mode, th, None if leg.mode == Mode.FREE else xi - alpha))
        return out
