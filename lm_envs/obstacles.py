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

Random layouts (:class:`ObstacleLayout`) put 1-3 circles on the arm's way between
the start and the goal and keep only layouts that :func:`solvable` accepts: a
breadth-first search of the free configurations on a grid over (shoulder x,
theta1) with the moves the contact controller can make (:func:`grid_path`).
Rejected layouts are resampled from the same generator.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from numbers import Real
from typing import Any, Mapping, Sequence

import numpy as np

from lm_envs.robot import RobotModel

MAX_OBSTACLES = 3           # slots of the observation (padded and flagged)
OBSTACLE_FIELDS = ("dx", "y", "r", "present")   # per slot: x - xi (relative to the shoulder), y, r, 1/0
LINK_RADIUS = 0.01          # [m] collision radius of the link segments (thin rods)
MIN_GROUND_GAP = 0.05       # [m] a circle's lowest point must be this far above the contact line
GAP_ROUNDING = 1.0e-12      # [m] rounding of y - r allowed in the check (a layout raised to y = r + gap)
START_MARGIN = 0.05         # [m] a circle must keep this from the arm at the start (and lifted from it)
NO_OBSTACLE = 1.0e3         # [m] obstacle_clearance reported when there are no circles
MAX_EXTENT = 100.0          # [m] bound of a circle's |x|, y and r: far beyond any rail and arm (< 10 m),
                            # close enough that every observation stays finite in float32

# solvability check (ObstacleLayout): grid and the margin that makes a path between
# adjacent free cell centres collision-free (a cell step moves any arm point by at
# most |d xi| + 2 l |d theta1|; half of it is the margin)
GRID_DX = 0.04              # [m]
GRID_DTH = 0.03             # [rad]
FOLD_SWING_MARGIN = 0.05    # [rad] strokes and swings keep theta1 this much farther from the fold band
GRID_OVERSHOOT = 0.5        # [m] the grid spans the shoulder's way plus this on both sides
MIN_STROKE_SPAN = 0.15      # [m of delta] a usable contact stroke moves the slider at least this
SOLVABLE_CLEARANCE = 0.03   # [m] clearance beyond the grid's own margin (the geometric planner's PLAN_MARGIN)


def _number(v: Any) -> float:
    """A circle coordinate: a real number (not a bool or a string)."""
    if isinstance(v, (bool, np.bool_, str, bytes)) or not isinstance(v, Real):
        raise TypeError(v)
    return float(v)


def check_obstacles(circles: Any, name: str = "obstacles") -> tuple[tuple[float, float, float], ...]:
    """Validated circles as a tuple of (x, y, r) floats.

    Raises ValueError for anything but a sequence of at most ``MAX_OBSTACLES`` finite
    triples with r > 0 and the circle above the contact line (y - r >= MIN_GROUND_GAP).
    """
    if isinstance(circles, (str, bytes, Mapping)):
        raise ValueError(f"{name} must be a sequence of (x, y, r) circles [m], got {circles!r}")
    try:
        items = [tuple(_number(v) for v in c) for c in circles]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of (x, y, r) circles [m] of numbers, got {circles!r}") from None
    if len(items) > MAX_OBSTACLES:
        raise ValueError(f"{name} has {len(items)} circles; at most {MAX_OBSTACLES} (the observation's slots)")
    for c in items:
        if len(c) != 3 or not all(math.isfinite(v) for v in c):
            raise ValueError(f"{name}: each circle is three finite numbers (x, y, r) [m], got {c!r}")
        x, y, r = c
        if max(abs(x), abs(y), r) > MAX_EXTENT:
            raise ValueError(f"{name}: circle {c!r} lies beyond {MAX_EXTENT} m of the shoulder (|x|, y, r <= "
                             f"{MAX_EXTENT}): no robot reaches there")
        if r <= 0.0:
            raise ValueError(f"{name}: circle {c!r} needs a radius r > 0")
        if y - r < MIN_GROUND_GAP - GAP_ROUNDING:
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


def clearance_at(model: RobotModel, xi: float, th1: float, th2: float,
                 circles: Sequence[tuple[float, float, float]]) -> float:
    """:func:`arm_clearance` of one configuration in plain floats (the planners'
    per-state validity check, where numpy's per-call overhead would dominate)."""
    if not circles:
        return NO_OBSTACLE
    l, rf = model.params.l, model.params.foot_radius
    ex, ey = xi + l * math.cos(th1), l * math.sin(th1)
    fx, fy = ex + l * math.cos(th1 + th2), ey + l * math.sin(th1 + th2)
    best = math.inf
    for cx, cy, r in circles:
        d = min(_point_segment(cx, cy, xi, 0.0, ex, ey) - LINK_RADIUS,
                _point_segment(cx, cy, ex, ey, fx, fy) - LINK_RADIUS,
                math.hypot(cx - fx, cy - fy) - rf) - r
        best = min(best, d)
    return best


def _point_segment(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = 0.0 if den <= 0.0 else min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / den))
    return math.hypot(px - (ax + t * dx), py - (ay + t * dy))


def s1_clearance(model: RobotModel, xi: Any, th1: Any, circles: Sequence[tuple[float, float, float]]) -> np.ndarray:
    """:func:`arm_clearance` with the foot on the contact line (S1: theta2 = -2 theta1)."""
    th1 = np.asarray(th1, float)
    return arm_clearance(model, xi, th1, -2.0 * th1, circles)


def lifted(model: RobotModel, th1: Any, height: float) -> tuple[np.ndarray, np.ndarray]:
    """(theta1, theta2) with the foot ``height`` straight above its S1 point at th1, on
    the same elbow branch (RobotModel.foot_ik, vectorised): where lift-off and
    touch-down move the arm, and the swings at the FREE clearance."""
    th1 = np.asarray(th1, float)
    l = model.params.l
    x = 2.0 * l * np.cos(th1)
    half = np.arccos(np.minimum(np.hypot(x, height), 2.0 * l - 1e-9) / (2.0 * l))
    base = np.arctan2(height, x)
    ahead = th1 < 0.5 * math.pi
    return np.where(ahead, base + half, base - half), np.where(ahead, -2.0 * half, 2.0 * half)


def hover_clearance(model: RobotModel, xi: Any, th1: Any, circles: Sequence[tuple[float, float, float]]
                    ) -> np.ndarray:
    """Smallest distance [m] to the circles of the arm on S1 at (xi, th1) and of the
    arm with its foot lifted straight up from there to half and to the full FREE
    clearance (:func:`lifted`): the configurations a stroke, a lift-off, a touch-down
    and a swing at the clearance pass through at that S1 point."""
    th1 = np.asarray(th1, float)
    out = s1_clearance(model, xi, th1, circles)
    for h in (0.5 * model.params.clearance, model.params.clearance):
        a, b = lifted(model, th1, h)
        out = np.minimum(out, arm_clearance(model, xi, a, b, circles))
    return out


def in_swing_band(model: RobotModel, th1: Any) -> np.ndarray:
    """Where no stroke or swing near the surface goes: the fold band
    (RobotModel.fold_limits) widened by FOLD_SWING_MARGIN, for the S1 point th1 or for
    the arm lifted from it (lifting next to the fold turns theta1 into the band).

    A swing across the fold at the clearance cannot keep the foot up (on S1 the foot
    is under the shoulder at theta1 = pi/2; measured: the FREE servo stalls, or swings
    the foot 2 m up over the shoulder), and next to the band link 2 is near vertical
    and a swing tracks the clearance worst (measured: the foot 3.6 cm above it at
    theta1 = 1.77). So a task stays on its start's side, away from the band."""
    th1 = np.asarray(th1, float)
    f_lo, f_hi = model.fold_limits()
    lo, hi = f_lo - FOLD_SWING_MARGIN, f_hi + FOLD_SWING_MARGIN
    band = (th1 > lo) & (th1 < hi)
    for h in (0.5 * model.params.clearance, model.params.clearance):
        a, _ = lifted(model, th1, h)
        band |= (a > lo) & (a < hi)
    return band


def _contact_rows(model: RobotModel, th: np.ndarray) -> np.ndarray:
    """Rows where a contact stroke may go with two rows to spare on each side (the
    planners keep their strokes inside the guards by a few hundredths of a radian)."""
    return np.array(_contact_rows_of(model, tuple(th.tolist())))


@functools.lru_cache(maxsize=64)
def _contact_rows_of(model: RobotModel, th: tuple[float, ...]) -> tuple[bool, ...]:
    return tuple(all(model.contact_theta1_ok(t + k * GRID_DTH) for k in (-2, -1, 0, 1, 2)) for t in th)


def free_grid(model: RobotModel, circles: Sequence[tuple[float, float, float]], x_lo: float, x_hi: float,
              margin: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(xs, th, free, contact): a grid over shoulder x in [x_lo, x_hi] (one column at
    0 for R2) and theta1 in [edge_guard, pi - edge_guard]; ``free[i, j]`` where the arm
    on S1 at (xs[j], th[i]), and lifted from there (:func:`hover_clearance`), keeps
    ``margin`` (default :func:`grid_margin`) from every circle, outside
    :func:`in_swing_band`; ``contact[i]`` where a contact stroke may go
    (RobotModel.contact_theta1_ok)."""
    p = model.params
    if margin is None:
        margin = grid_margin(model)
    th = np.arange(p.edge_guard, math.pi - p.edge_guard + 1e-9, GRID_DTH)
    xs = np.arange(x_lo, x_hi + GRID_DX, GRID_DX) if model.has_base else np.array([0.0])
    free = (hover_clearance(model, xs[None, :], th[:, None], circles) > margin) & ~in_swing_band(model, th)[:, None]
    return xs, th, free, _contact_rows(model, th)


def grid_margin(model: RobotModel) -> float:
    """The solvability check's margin [m]: half the largest arm-point move between
    adjacent grid cells (|d xi| + 2 l |d theta1|), plus SOLVABLE_CLEARANCE."""
    return 0.5 * (GRID_DX + 2.0 * model.params.l * GRID_DTH) + SOLVABLE_CLEARANCE


def grid_path(model: RobotModel, circles: Sequence[tuple[float, float, float]], start: dict[str, float],
              goal: dict[str, float], margin: float | None = None) -> list[tuple[float, float]] | None:
    """A shortest path (breadth first) of free cells (shoulder x, theta1) from the start
    to the goal's shoulder position with the moves the contact controller can make:
    theta1 alone (a swing in FREE, or a manipulation stroke: the shoulder stays),
    theta1 with the shoulder (a locomotion stroke) only between contact rows.
    None if the goal's column is not reached (R2: its one column, any contact row)."""
    x0 = float(start.get("xi", 0.0))
    x1 = float(goal.get("xi", x0))
    xs, th, free, contact = free_grid(model, circles, min(x0, x1) - GRID_OVERSHOOT, max(x0, x1) + GRID_OVERSHOOT,
                                      margin)
    th0 = float(start["theta1"])
    j0 = int(np.argmin(np.abs(xs - x0)))
    side = (th <= th0 + 0.5 * GRID_DTH) if th0 < 0.5 * math.pi else (th >= th0 - 0.5 * GRID_DTH)
    if not (side & free[:, j0]).any():
        return None                       # no free row on the start's side of the fold
    i0 = int(np.argmin(np.where(side & free[:, j0], np.abs(th - th0), np.inf)))   # the nearest free row of its side
    between = np.linspace(th0, th[i0], max(2, math.ceil(abs(th[i0] - th0) / 0.005) + 1))
    if np.any(hover_clearance(model, x0, between, circles) <= 0.0):
        return None                       # the start cannot swing out of the band without a touch
    j1 = int(np.argmin(np.abs(xs - x1)))
    if not free[i0, j0]:
        return None
    cells = _breadth_first(free, contact, (i0, j0), j1)
    return None if cells is None else [(float(xs[j]), float(th[i])) for i, j in cells]


def _breadth_first(free: np.ndarray, contact: np.ndarray, start: tuple[int, int], goal_col: int) -> list | None:
    """Cells from ``start`` to the first cell of ``goal_col`` in a contact row, breadth
    first. Moves: one row up or down; from a contact row also to the neighbouring
    columns, into contact rows. Compiled (:func:`lm_envs._grid.grid_bfs`: it runs at
    every reset of an obstacle env); the numba import waits for the first obstacle task."""
    from lm_envs import _grid

    path = _grid.grid_bfs(np.ascontiguousarray(free, dtype=np.bool_), np.ascontiguousarray(contact, dtype=np.bool_),
                            int(start[0]), int(start[1]), int(goal_col))
    return None if len(path) == 0 else [(int(i), int(j)) for i, j in path]


def solvable(model: RobotModel, circles: Sequence[tuple[float, float, float]], start: dict[str, float],
             goal: dict[str, float], margin: float | None = None) -> bool:
    """Whether the task can be done without touching the circles: :func:`grid_path`
    reaches the goal's shoulder position (R1, R3) and, if the platform must move (R2,
    R3), the free contact cells of some shoulder position on that path hold a
    manipulation stroke of at least MIN_STROKE_SPAN. (Those cells may lie on either
    side of the fold; on the start's side alone 20 of R2's first 200 layouts would
    fail it, all of which the geometric planner solves with shorter strokes.)"""
    path = grid_path(model, circles, start, goal, margin)
    if path is None:
        return False
    if not model.has_platform:
        return True
    lo = min(x for x, _ in path)
    xs, th, free, contact = free_grid(model, circles, lo, max(x for x, _ in path), margin)
    return _has_manipulation_stroke(model, free & contact[:, None], th)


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
    """Random circles in the way of the arm (the ``-Obstacles-v0`` ids).

    Args:
        count: (min, max) number of circles, inclusive (at most MAX_OBSTACLES).
        radius: (min, max) radius [m].
        along: (min, max) position of a circle's centre along the link it is put on,
            as a fraction of the link from its lower end (the shoulder or the foot).
        tries: layouts drawn before giving up (ValueError naming the task).

    Each circle is centred on the arm of a configuration the task passes through
    when the arm keeps its start posture: the shoulder uniform between its start and
    its goal (R2: fixed), theta1 uniform on the start's side of the fold within the
    contact range, on link 1 or link 2 (equally likely) at a fraction ``along`` of
    it, raised to MIN_GROUND_GAP above the contact line if lower. So the arm must
    fold under, reach around or straddle the circles. A layout is kept when no
    circle overlaps another or comes within START_MARGIN of the arm at the start,
    and :func:`solvable` accepts the task; otherwise it is redrawn (seeded: the
    env's generator).
    """

    count: tuple[int, int] = (1, 3)
    radius: tuple[float, float] = (0.06, 0.18)
    along: tuple[float, float] = (0.3, 1.0)
    tries: int = 200

    def __post_init__(self) -> None:
        for name in ("count", "radius", "along"):
            v = getattr(self, name)
            if isinstance(v, (str, bytes)) or not isinstance(v, (tuple, list)) or len(v) != 2:
                raise ValueError(f"ObstacleLayout.{name} must be a pair (min, max), got {v!r}")
            if not all(isinstance(x, Real) and not isinstance(x, bool) for x in v):
                raise ValueError(f"ObstacleLayout.{name} must be a pair of numbers, got {v!r}")
        lo, hi = self.count
        if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo <= hi <= MAX_OBSTACLES):
            raise ValueError(f"ObstacleLayout.count must be integers 1 <= min <= max <= {MAX_OBSTACLES}, "
                             f"got {self.count!r}")
        a, b = self.radius
        if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a <= b):
            raise ValueError(f"ObstacleLayout.radius must be finite with 0 < min <= max [m], got {self.radius!r}")
        a, b = self.along
        if not (0.0 <= a <= b <= 1.0):
            raise ValueError(f"ObstacleLayout.along must be fractions 0 <= min <= max <= 1, got {self.along!r}")
        if not (isinstance(self.tries, int) and self.tries >= 1):
            raise ValueError(f"ObstacleLayout.tries must be an int >= 1, got {self.tries!r}")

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
        th0 = float(start["theta1"])
        side = next(iv for iv in model.contact_theta1_intervals() if iv[0] - 1e-9 <= th0 <= iv[1] + 1e-9)
        x0 = float(start.get("xi", 0.0))
        x1 = float(goal["xi"]) if model.has_base else x0
        l = model.params.l
        circles: list[tuple[float, float, float]] = []
        for _ in range(n):
            r = float(rng.uniform(*self.radius))
            xs, th = float(rng.uniform(min(x0, x1), max(x0, x1))), float(rng.uniform(*side))
            t = float(rng.uniform(*self.along)) * l
            if rng.random() < 0.5:                       # link 1, from the shoulder
                x, y = xs + t * math.cos(th), t * math.sin(th)
            else:                                        # link 2, from the foot
                x, y = xs + 2.0 * l * math.cos(th) - t * math.cos(th), t * math.sin(th)
            circles.append((x, max(y, r + MIN_GROUND_GAP), r))
        for i, (xa, ya, ra) in enumerate(circles):
            for xb, yb, rb in circles[:i]:
                if math.hypot(xa - xb, ya - yb) < ra + rb:
                    return None
        if float(hover_clearance(model, x0, th0, circles)) < START_MARGIN:   # at the start and lifted from it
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
