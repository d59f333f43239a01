"""The configuration space on S1 ∩ cl(S0) among circles: :class:`CSpace` (coordinates,
validity, C-obstacle), :func:`point_cobstacle` in closed form, leaves and their samples,
OMPL's search (:func:`search`) and the path's :func:`waypoints`."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from baselines.geometric.config import COORDS, MOTION_RESOLUTION, PLAN_MARGIN, SEARCH_TIME, WAYPOINT_STEP
from lm_envs.obstacles import FOLD_SWING_MARGIN, arm_clearance, clearance_at, hover_clearance, in_swing_band
from lm_envs.robot import Mode, RobotModel


@dataclass(frozen=True)
class Leg:
    """One leaf of a plan: a transit (mode FREE: theta1 moves, xi and alpha stay) or a
    transfer (a contact mode: delta moves with U(theta1), split by the mode).
    ``start`` and ``end`` are (xi, alpha, theta1)."""

    mode: Mode
    start: tuple[float, float, float]
    end: tuple[float, float, float]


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
