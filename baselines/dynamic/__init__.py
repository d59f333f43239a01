"""The dynamic (torque-level) oracle of paper Sec. 5: time-optimal contact strokes
and torque-limited swings, acting through ``control="torque"`` at the env's 10 Hz.

Pieces, from the bottom up (modules: :mod:`~baselines.dynamic.config` for the tuning
constants and :class:`DynamicConfig`, :mod:`~baselines.dynamic.leaf`,
:mod:`~baselines.dynamic.stroke`, :mod:`~baselines.dynamic.swing`,
:mod:`~baselines.dynamic.planner`, :mod:`~baselines.dynamic.executor`):

* :class:`LeafTable`: the environment's acceleration bounds along a contact leaf
  (:func:`baselines.dynamics.env_dynamics`: link masses, rolling foot, the
  controller's cone margin and preload) tabulated per side of the fold, with fast
  rest-to-rest durations (:func:`baselines.dynamics.phase_plane`, the integration of
  :func:`baselines.dynamics.profile`) and the smallest torques that realise an s''
  with CONE_SLACK of friction-cone slack.
* :class:`StrokeControl`: one contact-ended stroke under the zero-order hold of an
  env step: full acceleration while the next step's state stays below the braking
  curve (PLAN_BRAKE of the braking bound), else the constant s'' that lands the next
  step on it; the last millimetres by two-step deadbeat feedback where the bounds
  allow it. Every s'' is inside the bounds, so the force keeps the cone margin.
  The leaf speed is read from the sliders (heavy, they do not ring with the links).
* :func:`lift_control`: a brake-ended stroke: accelerate, press a step without
  traction, lift the foot straight up while the sliders coast, and let the brakes
  stop them (:class:`Travel`: R1/R2's stabiliser brakes once the foot is CONTACT_GAP
  up; R3's oracle brakes from the next step). The braking half of the stroke goes;
  the stopping point is steered over a receding horizon of steps. R3 sets its own
  brakes and its grooves are frictionless, so its sliders may coast on with the foot
  held COAST_HEIGHT up for whole steps before braking (Travel.coasts): one stroke
  reaches past its leaf, where R1/R2 need another stroke and a swing.
* :class:`SwingPath`: a FREE swing: one smooth foot path (vertical lift-off,
  SWING_HEIGHT in the middle, vertical descent) time-scaled by a bang-bang profile
  whose inverse-dynamics torques use SWING_TORQUE of tau_max, then a hover, a slow
  touch-down and a pressing landing. Tracked at 10 Hz by a two-step least-squares
  fit of the torques through the arm's predicted motion (:func:`predict_arm`, the
  closed-form arm model :func:`arm_terms`). Around it the executor presses gently
  before the lift-off (RELEASE_STEPS), lifts the foot straight up (LIFT_ACCEL) and
  settles after the landing (SETTLE_STEPS): a torque step on the 0.02 kg links
  otherwise slides the foot.
* :class:`DynamicPlanner`: chooses strokes for time: each mode's share of the goal
  (R3: every decomposition into two of LOCOMOTION, MANIPULATION, LOCO_MANIP, both
  orders, with and without lifting off between the two), the first stroke from where
  the foot is or after a swing, the others placed on their side where they are
  fastest, the number of swings that is fastest, or (R3) one stroke across the side
  that coasts the rest; strokes end on the brakes except before a mode switch in
  contact.
* :class:`DynamicExecutor`: one env's state machine (stroke, swing), re-planning
  from the measured state after every stroke and swing, and landing again when a
  stroke loses its foot.

Why each piece is so, with the measurements: ``docs/decisions/010-dynamic-oracle.md``;
the contact losses and refills: ``docs/experiments.md``.
"""
from baselines.dynamic.config import DynamicConfig
from baselines.dynamic.executor import (
           HOLD,
           DynamicExecutor,
           DynamicReport,
           StrokeRun,
           fly_stroke,
)
from baselines.dynamic.leaf import (
           LeafTable,
           Travel,
           penetration_drift,
           s_per_delta,
           travel_of,
)
from baselines.dynamic.planner import DynamicPlan, DynamicPlanner, Stroke, Swing
from baselines.dynamic.stroke import StrokeControl, lift_control
from baselines.dynamic.swing import (
           SwingPath,
           foot_accel_torques,
           foot_step_torques,
           predict_arm,
)

__all__ = ["HOLD", "DynamicConfig", "DynamicExecutor", "DynamicPlan", "DynamicPlanner", "DynamicReport", "LeafTable",
           "Stroke", "StrokeControl", "StrokeRun", "Swing", "SwingPath", "Travel", "fly_stroke", "foot_accel_torques",
           "foot_step_torques", "lift_control", "penetration_drift", "predict_arm", "s_per_delta", "travel_of"]
