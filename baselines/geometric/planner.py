""":class:`GeometricPlanner`: search, reduce and merge into a :class:`GeometricPlan`
that the shared kinematic executor runs."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from baselines.geometric.config import BACKOUT_STEP, CANDIDATES, GOAL_STATES, PLAN_MARGIN, SEARCH_TIME
from baselines.geometric.cspace import CSpace, Leg, search, waypoints
from baselines.geometric.staircase import Staircase, merge
from baselines.planner import KinematicPlanner, Plan, Primitive
from lm_envs.obstacles import arm_clearance, grid_path
from lm_envs.robot import Mode, RobotModel


@dataclass
class GeometricPlan(Plan):
    """A :class:`Plan` with its leaves, the OMPL path it follows (C-space
    coordinates of :data:`COORDS`) and the planning time [s]."""

    legs: list[Leg] = field(default_factory=list)
    path: list[tuple[float, ...]] = field(default_factory=list)
    plan_time: float = 0.0
    solved: bool = True
    fallback: bool = False     # the grid path was reduced (OMPL's could not be)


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
