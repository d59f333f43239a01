"""Circular obstacles: validation, the arm's distance to them, random layouts.

The paper's obstacles (Sec. 3, Fig. 4, 6, 7, 11, 12) are static discs in the
robot's workspace. Here a circle is ``(x, y, r)`` [m] in the world frame. The
links (segments of radius ``LINK_RADIUS``) and the foot disc collide with them
in Pymunk; the ground line, the grooves and the platform never do (a circle must
lie above the contact line: ``y - r >= MIN_GROUND_GAP``).

Everything here is geometry of :class:`lm_envs.robot.RobotModel` (the shoulder at
(xi, 0), links of length l, the foot disc at the end of link 2), vectorised over
configurations with numpy so that the environment, the layout check and the
geometric planner (:mod:`baselines.geometric`) share one collision model.

Random layouts (:class:`ObstacleLayout`) put 1-3 circles across the way between
the start and the goal and keep only layouts that :func:`solvable` accepts: a
flood fill of the free configurations on a grid over (shoulder x, theta1) with the
moves the contact controller can make (see :func:`solvable`). Rejected layouts are
resampled from the same generator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from lm_envs.robot import RobotModel

MAX_OBSTACLES = 3           # slots of the observation (padded and flagged)
OBSTACLE_FIELDS = ("dx", "y", "r", "present")   # per slot: x - xi (relative to the shoulder), y, r, 1/0
LINK_RADIUS = 0.01          # [m] collision radius of the link segments (thin rods)
MIN_GROUND_GAP = 0.05       # [m] a circle's lowest point must be this far above the contact line
START_MARGIN = 0.05         # [m] a circle must keep this from the arm at the start
COLLISION_WEIGHT = 1.0      # reward penalty per step with a robot-obstacle contact (env kwarg)
NO_OBSTACLE = 1.0e3         # [m] obstacle_clearance reported when there are no circles

# solvability check (ObstacleLayout): grid and the margin that makes a path between
# adjacent free cell centres collision-free (a cell step moves any arm point by at
# most |d xi| + 2 l |d theta1|; half of it is the margin)
GRID_DX = 0.04              # [m]
GRID_DTH = 0.03             # [rad]
MIN_STROKE_SPAN = 0.15      # [m of delta] a usable contact stroke moves the slider at least this


def check_obstacles(circles: Any, name: str = "obstacles") -> tuple[tuple[float, float, float], ...]:
    """Validated circles as a tuple of (x, y, r) floats.

    Raises ValueError for anything but a sequence of at most ``MAX_OBSTACLES`` finite
    triples with r > 0 and the circle above the contact line (y - r >= MIN_GROUND_GAP).
    """
    try:
        items = [tuple(float(v) for v in c) for c in circles]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of (x, y, r) circles [m], got {circles!r}") from None
    if len(items) > MAX_OBSTACLES:
        raise ValueError(f"{name} has {len(items)} circles; at most {MAX_OBSTACLES} (the observation's slots)")
    for c in items:
        if len(c) != 3 or not all(math.isfinite(v) for v in c):
            raise ValueError(f"{name}: each circle is three finite numbers (x, y, r) [m], got {c!r}")
        x, y, r = c
        if r <= 0.0:
            raise ValueError(f"{name}: circle {c!r} needs a radius r > 0")
        if y - r < MIN_GROUND_GAP:
            raise ValueError(f"{name}: circle {c!r} reaches below y = {MIN_GROUND_GAP} m: circles must lie above "
                             f"the ground, the grooves and the platform (y - r >= {MIN_GROUND_GAP})")
    return tuple(items)


def _segment_distance(px, py, ax, ay, bx, by):
    """Distance from points p to segments a-b (numpy broadcasting)."""
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = np.clip(((px - ax) * dx + (py - ay) * dy) / np.where(den > 0, den, 1.0), 0.0, 1.0)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def arm_clearance(model: RobotModel, xi: Any, th1: Any, th2: Any, circles: Sequence[tuple[float, float, float]]
                  ) -> np.ndarray:
    """Smallest distance [m] between the robot (both links as segments of radius
    LINK_RADIUS, the foot disc) and the circles, per configuration (shoulder at
    (xi, 0)); negative where they overlap; NO_OBSTACLE without circles. Broadcasts
    over xi, th1, th2."""
    xi, th1, th2 = np.broadcast_arrays(np.asarray(xi, float), np.asarray(th1, float), np.asarray(th2, float))
    if not circles:
        return np.full(xi.shape, NO_OBSTACLE)
    l, rf = model.params.l, model.params.foot_radius
    ex, ey = xi + l * np.cos(th1), l * np.sin(th1)
    fx, fy = ex + l * np.cos(th1 + th2), ey + l * np.sin(th1 + th2)
    out = np.full(xi.shape, np.inf)
    for cx, cy, r in circles:
        d1 = _segment_distance(cx, cy, xi, 0.0, ex, ey) - LINK_RADIUS
        d2 = _segment_distance(cx, cy, ex, ey, fx, fy) - LINK_RADIUS
        d3 = np.hypot(cx - fx, cy - fy) - rf
        out = np.minimum(out, np.minimum(np.minimum(d1, d2), d3) - r)
    return out


def s1_clearance(model: RobotModel, xi: Any, th1: Any, circles: Sequence[tuple[float, float, float]]) -> np.ndarray:
    """:func:`arm_clearance` with the foot on the contact line (S1: theta2 = -2 theta1)."""
    th1 = np.asarray(th1, float)
    return arm_clearance(model, xi, th1, -2.0 * th1, circles)


def _contact_rows(model: RobotModel, th: np.ndarray) -> np.ndarray:
    return np.array([model.contact_theta1_ok(float(t)) for t in th])


def solvable(model: RobotModel, circles: Sequence[tuple[float, float, float]], start: dict[str, float],
             goal: dict[str, float], margin: float | None = None) -> bool:
    """Whether the task can be done without touching the circles, by a flood fill on
    a grid over (shoulder x, theta1) of the configurations on S1 that keep
    ``margin`` (default: half the largest arm-point move between adjacent cells) from
    every circle. Moves: theta1 alone anywhere in [edge_guard, pi - edge_guard]
    (a swing in FREE, or R2/R3's manipulation: the shoulder stays), and theta1 with
    the shoulder (a locomotion stroke) only where a contact stroke may go
    (RobotModel.contact_theta1_ok). Solvable when a cell of the goal's shoulder
    position is reached (R1, R3) and, if the platform must move (R2, R3), the
    reached cells include a manipulation stroke of at least MIN_STROKE_SPAN.
    """
    p = model.params
    if margin is None:
        margin = 0.5 * (GRID_DX + 2.0 * p.l * GRID_DTH)
    th = np.arange(p.edge_guard, math.pi - p.edge_guard + 1e-9, GRID_DTH)
    contact = _contact_rows(model, th)
    x0 = float(start.get("xi", 0.0))
    if model.has_base:
        x1 = float(goal["xi"])
        lo, hi = min(x0, x1) - 2.0 * p.l, max(x0, x1) + 2.0 * p.l
        xs = np.arange(lo, hi + GRID_DX, GRID_DX)
    else:
        xs = np.array([0.0])
    free = s1_clearance(model, xs[None, :], th[:, None], circles) > margin      # (rows, cols)
    i0 = int(np.argmin(np.abs(th - float(start["theta1"]))))
    j0 = int(np.argmin(np.abs(xs - x0)))
    if not free[i0, j0]:
        return False
    reach = np.zeros_like(free)
    reach[i0, j0] = True
    horiz = free & contact[:, None]
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        side = np.zeros_like(reach)
        side[:, 1:] |= reach[:, :-1] & horiz[:, :-1]
        side[:, :-1] |= reach[:, 1:] & horiz[:, 1:]
        grown |= side & horiz
        grown &= free
        if (grown == reach).all():
            break
        reach = grown
    if model.has_base and not reach[:, int(np.argmin(np.abs(xs - float(goal["xi"]))))].any():
        return False
    if model.has_platform and not _has_manipulation_stroke(model, reach & contact[:, None], th):
        return False
    return True


def _has_manipulation_stroke(model: RobotModel, cells: np.ndarray, th: np.ndarray) -> bool:
    """Some column holds a run of reachable contact rows whose stroke moves delta by
    at least MIN_STROKE_SPAN (rows are contiguous within one side)."""
    for col in cells.T:
        run: list[float] = []
        for ok, t in zip(list(col) + [False], list(th) + [0.0]):
            if ok and (not run or t - run[-1] < 1.5 * GRID_DTH):
                run.append(float(t))
                continue
            if len(run) > 1 and abs(model.delta_change(run[0], run[-1])) >= MIN_STROKE_SPAN:
                return True
            run = [float(t)] if ok else []
    return False


@dataclass(frozen=True)
class ObstacleLayout:
    """Random circles across the way between start and goal (the ``-Obstacles-v0`` ids).

    Args:
        count: (min, max) number of circles, inclusive (at most MAX_OBSTACLES).
        radius: (min, max) radius [m].
        height: (min, max) height of the circle's centre above the contact line [m];
            a circle whose lowest point falls below MIN_GROUND_GAP is raised to it.
        tries: layouts drawn before giving up (ValueError naming the task).

    Circles are placed along the way the arm sweeps: R1 and R3 with x uniform
    between the start's and the goal's shoulder position (plus 0.5 m ahead of the
    goal), R2 (the shoulder is fixed) within the arm's reach |x| <= 1.6 m. A layout
    is kept when no circle overlaps another or comes within START_MARGIN of the
    arm at the start, and :func:`solvable` accepts the task; otherwise it is
    redrawn.
    """

    count: tuple[int, int] = (1, 3)
    radius: tuple[float, float] = (0.06, 0.18)
    height: tuple[float, float] = (0.25, 1.0)
    tries: int = 200

    def __post_init__(self) -> None:
        lo, hi = self.count
        if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi <= MAX_OBSTACLES):
            raise ValueError(f"ObstacleLayout.count must be integers 1 <= min <= max <= {MAX_OBSTACLES}, "
                             f"got {self.count!r}")
        for name in ("radius", "height"):
            a, b = getattr(self, name)
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a <= b):
                raise ValueError(f"ObstacleLayout.{name} must be finite with 0 < min <= max, got {(a, b)!r}")
        if self.tries < 1:
            raise ValueError(f"ObstacleLayout.tries must be >= 1, got {self.tries!r}")

    def sample(self, model: RobotModel, rng: np.random.Generator, start: dict[str, float],
               goal: dict[str, float]) -> tuple[tuple[float, float, float], ...]:
        """Circles for one task (start has theta1 and the sliders, goal the sliders)."""
        for _ in range(self.tries):
            circles = self._draw(model, rng, start, goal)
            if circles is not None and solvable(model, circles, start, goal):
                return circles
        raise ValueError(f"no solvable obstacle layout in {self.tries} draws for start {start}, goal {goal}; "
                         f"widen ObstacleLayout (fewer or smaller circles)")

    def _draw(self, model: RobotModel, rng: np.random.Generator, start: dict[str, float],
              goal: dict[str, float]) -> tuple[tuple[float, float, float], ...] | None:
        n = int(rng.integers(self.count[0], self.count[1] + 1))
        if model.has_base:
            x0, x1 = float(start["xi"]), float(goal["xi"])
            ahead = 0.5 if x1 >= x0 else -0.5
            lo, hi = sorted((x0, x1 + ahead))
        else:
            lo, hi = -1.6, 1.6
        circles: list[tuple[float, float, float]] = []
        for _ in range(n):
            r = float(rng.uniform(*self.radius))
            y = max(float(rng.uniform(*self.height)), r + MIN_GROUND_GAP)
            circles.append((float(rng.uniform(lo, hi)), y, r))
        for i, (xa, ya, ra) in enumerate(circles):
            for xb, yb, rb in circles[:i]:
                if math.hypot(xa - xb, ya - yb) < ra + rb:
                    return None
        th1 = float(start["theta1"])
        if float(s1_clearance(model, start.get("xi", 0.0), th1, circles)) < START_MARGIN:
            return None
        return tuple(sorted(circles))


def obstacle_features(circles: Sequence[tuple[float, float, float]], xi: float) -> list[float]:
    """The observation's obstacle entries: per slot (x - xi, y, r, 1), padded with zeros."""
    out: list[float] = []
    for x, y, r in circles:
        out += [x - xi, y, r, 1.0]
    out += [0.0] * (len(OBSTACLE_FIELDS) * (MAX_OBSTACLES - len(circles)))
    return out


def obstacles_from_fields(fields: dict[str, Any], xi: Any) -> list[tuple[float, float, float]]:
    """Circles (world frame) of one decoded observation (``decode_observation``)."""
    out = []
    for i in range(MAX_OBSTACLES):
        if float(fields.get(f"obstacle{i}_present", 0.0)) > 0.5:
            out.append((float(fields[f"obstacle{i}_dx"]) + float(xi), float(fields[f"obstacle{i}_y"]),
                        float(fields[f"obstacle{i}_r"])))
    return out


def obstacle_field_names() -> tuple[str, ...]:
    """Names of the observation's obstacle entries, in order."""
    return tuple(f"obstacle{i}_{f}" for i in range(MAX_OBSTACLES) for f in OBSTACLE_FIELDS)
