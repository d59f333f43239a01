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

Modules: :mod:`~baselines.geometric.config` (tuning constants), :mod:`~baselines.geometric.cspace`,
:mod:`~baselines.geometric.staircase`, :mod:`~baselines.geometric.planner`.
"""
from baselines.geometric.config import PLAN_MARGIN
from baselines.geometric.cspace import CSpace, Leg, leaf_u, leg_samples, point_cobstacle, search, waypoints
from baselines.geometric.planner import GeometricPlan, GeometricPlanner
from baselines.geometric.staircase import Staircase, merge

__all__ = ["PLAN_MARGIN", "CSpace", "GeometricPlan", "GeometricPlanner", "Leg", "Staircase", "leaf_u", "leg_samples",
           "merge", "point_cobstacle", "search", "waypoints"]
