"""Tuning constants of the dynamic oracle (units and reasons beside each) and
:class:`DynamicConfig`, the validated frozen set of knobs a caller may vary."""
from __future__ import annotations

from dataclasses import dataclass

# --- bounds and strokes
TABLE_POINTS = 161        # grid points of the bounds table per side of the fold
STROKE_POINTS = 41        # grid points of a duration estimate (the planner's)
ENV_MODEL = "env"         # the bounds model the oracle plans with (baselines.dynamics.MODELS)
CONE_SLACK = 0.3          # [N] friction-cone slack the stroke torques keep (more where the box forces it)
SLIDE_HOLD = 0.1          # [N] least normal force the torques keep with the foot free to slide (where the cone allows)
PLAN_BRAKE = 0.95         # share of the braking bound in the braking curve (the rest: feedback reserve)
END_TOL = 1.5e-3          # [m] a stroke ends this close to its target ...
END_SPEED = 5.0e-3        # [m/s] ... and this slow
DEADBEAT_ZONE = 4.0e-3    # [m] closer than this, and slower than DEADBEAT_SPEED: deadbeat feedback
DEADBEAT_SPEED = 0.02     # [m/s]
LOST_HEIGHT = 3.0e-3      # [m] a stroke whose foot centre is this high has lost its contact
# --- swings
SWING_HEIGHT = 0.05       # [m] foot-centre height of a swing's middle
SWING_TORQUE = 0.6        # share of tau_max the swing's feed-forward torques use (the rest: feedback)
SWING_POINTS = 241        # points of a swing path ...
ESTIMATE_POINTS = 61      # ... and of the planner's swing-time estimates
HOVER = 0.006             # [m] the swing's path ends this high above its landing point, at rest ...
HOVER_HOLD = 0.2          # [s] ... holds there while the tracking settles ...
TOUCH_SPEED = 0.03        # [m/s] ... then descends vertically at this speed ...
SWING_PRESS = 0.006       # [m] ... to this far below the contact line (it lands pressing: a reference that
                          #     stops near the surface makes the tracker brake, and the foot bounces off)
LANDED_HEIGHT = 1.0e-4    # [m] a swing has landed when the foot centre is this low (or touches)
SETTLE_PRESS = 2.0        # [preloads] normal force of the release and settle steps
RELEASE_STEPS = 1         # env steps of that press before a lift-off ...
SETTLE_STEPS = 1          # ... and after a touch-down
LIFT_ACCEL = 0.5          # [m/s^2] a swing's lift-off: one step up at this, one braking (~5 mm, at rest)
LIFT_STEPS = 2            # env steps of that lift-off
LIFT_UP = 8.0             # [m/s^2] vertical foot acceleration of a brake-ended stroke's lift-off
LIFT_SLACK = 2.0e-3       # [m] a brake-ended stroke lifts off when its stop is this close to s1
LIFT_HORIZON = 60         # [steps] the look-ahead of a brake-ended stroke's lift-off
STOP_STEPS = 2            # env steps that stop the arm in the air after a brake-ended stroke ...
STOP_HEIGHT = 0.015       # [m] ... with the foot this high
COAST_HEIGHT = 0.04       # [m] ... or this high over coasting sliders (their brakes' jolt swings the arm down ~15 mm)
UNLOAD_STEPS = 1          # env steps of pressing without traction before that lift-off (a torque step slides the foot)
RAMP = 0.5                # share of s'' in a stroke's first step (the same)
SWING_SETTLE = 0.4        # [s] the planner's allowance for release, lift-off and settle ...
AIR_SETTLE = 0.1          # [s] ... and for the settle of a swing that starts in the air (its stop: Travel.time)
SWING_LIMIT = 4.0         # a swing not landed after this many planned durations (+1 s) is re-planned
PREDICT_SUBSTEPS = 6      # Runge-Kutta steps of the swing's one-step prediction
PREDICT_RATE_LIMIT = 100.0  # [rad/s] a prediction past this rate is out of range
NEWTON_ITERATIONS = 2     # Gauss-Newton iterations of the swing's two-step tracking
SWING_TRUST = 0.25        # [tau_max] largest torque change of one Gauss-Newton step
# --- planning
PLACEMENTS = 13           # candidate start points of a placed stroke on its side
PLACE_MARGIN = 0.02       # [m] of delta: placed strokes keep this far from their side's ends (landing error)
MIN_STROKE = 2.0e-3       # [m] of delta: shorter shares of a goal are left to the tolerance
# --- refills (module docstring)
REFILL_MARGIN = 1.2       # a stroke step refills when the foot's penetration is below this many next-step drifts ...
REFILL_FLOOR = 8.0e-6     # [m] ... plus this (the observed height reads up to ~8 um deeper than the contact under load)
REFILL_MIN_DRIFT = 2.0e-8  # [m] ... and the next step drifts more than this (a foot at rest keeps its contact)
REFILL_FLOOR_RATE = 0.2   # [rad/s] ... at this link-1 rate, in proportion to it (the reading's offset grows with the rate) ...
REFILL_FLOOR_LOW = 2.0e-6  # [m] ... and no less than this (slow strokes' readings are within ~1 um of the contact)
REFILL_SHARE = 0.2        # share of the stroke's s'' and cone slack in a refill step (the contact force drops to ~1/5)
REFILL_LEAD = 2           # refill steps a contact-ended stroke's braking keeps in reserve while one is to come ...
UNLOAD_STEP = 1.0         # [N] largest drop of the normal force from one stroke step to the next (_limit_unload)


@dataclass(frozen=True)
class DynamicConfig:
    """The executor's refill knobs (module docstring; defaults: the module constants of
    the same names). ``make_oracle(env, "dynamic", config=DynamicConfig(...))`` and
    :func:`fly_stroke` take one; tests vary them here instead of patching the module.

    Args:
        refill_floor: [m] penetration kept above the next step's drift at REFILL_FLOOR_RATE.
        refill_floor_low: [m] the smallest such floor (slow strokes).
        refill_floor_rate: [rad/s] the link-1 rate at which the floor is refill_floor.
        refill_share: share of the stroke's s'' and cone slack in a refill step, in (0, 1].
        refill_lead: refill steps of braking reserve of a contact-ended stroke, >= 0.
    """

    refill_floor: float = REFILL_FLOOR
    refill_floor_low: float = REFILL_FLOOR_LOW
    refill_floor_rate: float = REFILL_FLOOR_RATE
    refill_share: float = REFILL_SHARE
    refill_lead: int = REFILL_LEAD

    def __post_init__(self) -> None:
        if not (self.refill_floor >= 0 and self.refill_floor_low >= 0 and self.refill_floor_rate > 0):
            raise ValueError("DynamicConfig: refill_floor and refill_floor_low must be >= 0, refill_floor_rate > 0")
        if not 0.0 < self.refill_share <= 1.0:
            raise ValueError(f"DynamicConfig.refill_share must lie in (0, 1], got {self.refill_share!r}")
        if isinstance(self.refill_lead, bool) or not isinstance(self.refill_lead, int) or self.refill_lead < 0:
            raise ValueError(f"DynamicConfig.refill_lead must be an int >= 0, got {self.refill_lead!r}")
