"""The geometric planner's tuning constants (units and reasons beside each)."""
from __future__ import annotations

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
