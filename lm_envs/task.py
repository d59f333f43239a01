"""The task layer: the task's keywords (:class:`TaskConfig`), success, goal distance,
reward terms, reward and the contact facts of the info, computed once for the single env (:class:`lm_envs.env.LMRobotEnv`) and the
batch (:class:`lm_envs.vector.LMRobotVectorEnv`).

Every function takes per-slider sequences whose entries are floats (one env) or equal-
length arrays (one entry per robot of a batch) and uses operations that mean the same
on both (``+ - * abs``, comparisons, ``&``; a square root and a mask where the types
need their own), so that one robot of a batch gets the numbers of its single env bit
for bit (``tests/test_vector.py``). Changing a reward
term or the success rule here changes both; the rollout hashes record the result.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

# default reward weights (env kwargs of the same names, lower case)
PROGRESS_WEIGHT = 10.0   # reward per metre of progress toward the goal
SUCCESS_BONUS = 10.0     # reward on the success step
SLIP_WEIGHT = 100.0      # penalty per metre of foot slip
EFFORT_WEIGHT = 0.005    # penalty per step of mean (tau/tau_max)^2 summed over joints
COLLISION_WEIGHT = 1.0   # penalty per step with a robot-obstacle contact (obstacle envs)
SLIP_EVENT = 1.0e-3      # [m] a step whose foot slip exceeds this is a slip event (info["slip_event"])
REWARD_KWARGS = ("progress_weight", "success_bonus", "slip_weight", "effort_weight", "collision_weight")
DEFAULT_TOLERANCE = 0.02            # [m] success: every slider this close to its goal ...
DEFAULT_VELOCITY_TOLERANCE = 0.01   # [m/s] ... and slower than this
DEFAULT_GOAL_RANGE = (0.05, 2.0)    # [m] sampled |goal - start| per slider
DEFAULT_START_RANGE = 1.0           # [m] sampled |start| per slider
DEFAULT_THETA1_RANGE = (0.6, math.pi - 0.6)   # [rad] sampled start angle (minus the fold band)
TASK_KWARGS = ("goal_range", "start_range", "theta1_range", "tolerance", "velocity_tolerance") + REWARD_KWARGS
FORCE_FLOOR = 1e-9       # [N] below this normal force a contact's friction margin is not defined (taken as 1)


@dataclass(frozen=True)
class RewardWeights:
    """The dense reward's weights (the env kwargs of the same names).

    Args:
        progress_weight: reward per metre the goal distance shrinks in a step.
        success_bonus: reward on a success step.
        slip_weight: penalty per metre of foot slip in a step.
        effort_weight: penalty per unit of the step's mean normalised squared torque.
        collision_weight: penalty per step with a robot-obstacle contact (obstacle envs).
    """

    progress_weight: float = PROGRESS_WEIGHT
    success_bonus: float = SUCCESS_BONUS
    slip_weight: float = SLIP_WEIGHT
    effort_weight: float = EFFORT_WEIGHT
    collision_weight: float = COLLISION_WEIGHT

    def __post_init__(self) -> None:
        for k in REWARD_KWARGS:
            v = getattr(self, k)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{k} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, k, float(v))

    def as_dict(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in REWARD_KWARGS}


def finite_pair(value: Any, name: str) -> tuple[float, float]:
    """``value`` as a (low, high) pair of finite floats with low <= high (ValueError naming ``name``)."""
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high) of numbers, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise ValueError(f"{name} must be finite with low <= high, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class TaskConfig:
    """The task keywords of ``gym.make`` (the env kwargs of the same names fill it),
    validated as numbers here; the env checks them against its robot (reach, start
    angles) on top.

    Args:
        goal_range: (low, high) [m] of the sampled goal displacement per slider.
        start_range: [m] bound of the sampled start position per slider.
        theta1_range: (low, high) [rad] of the sampled start angle.
        tolerance: [m] success: every slider this close to its goal ...
        velocity_tolerance: [m/s] ... and slower than this.
        weights: the dense reward's weights.
    """

    goal_range: tuple[float, float] = DEFAULT_GOAL_RANGE
    start_range: float = DEFAULT_START_RANGE
    theta1_range: tuple[float, float] = DEFAULT_THETA1_RANGE
    tolerance: float = DEFAULT_TOLERANCE
    velocity_tolerance: float = DEFAULT_VELOCITY_TOLERANCE
    weights: RewardWeights = RewardWeights()

    def __post_init__(self) -> None:
        lo, hi = finite_pair(self.goal_range, "goal_range")
        if lo < 0:
            raise ValueError(f"goal_range must be non-negative magnitudes, got {self.goal_range!r}")
        object.__setattr__(self, "goal_range", (lo, hi))
        object.__setattr__(self, "theta1_range", finite_pair(self.theta1_range, "theta1_range"))
        for name in ("start_range", "tolerance", "velocity_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.tolerance <= 0 or self.velocity_tolerance <= 0:
            raise ValueError("tolerance and velocity_tolerance must be > 0")

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> TaskConfig:
        """From the env kwargs of :data:`TASK_KWARGS` (the reward weights among them)."""
        w = {k: kwargs.pop(k) for k in REWARD_KWARGS if k in kwargs}
        return cls(**kwargs, weights=RewardWeights(**w))

    def as_kwargs(self) -> dict[str, Any]:
        """The env kwargs that rebuild this task (pickling, copies, the batch)."""
        return {"goal_range": self.goal_range, "start_range": self.start_range, "theta1_range": self.theta1_range,
                "tolerance": self.tolerance, "velocity_tolerance": self.velocity_tolerance, **self.weights.as_dict()}


def errors(goal: Sequence[Any], position: Sequence[Any]) -> list[Any]:
    """Goal minus position per slider [m]."""
    return [g - x for g, x in zip(goal, position)]


def distance(err: Sequence[Any]) -> Any:
    """The Euclidean goal distance [m] of the per-slider errors."""
    d2 = err[0] * err[0]
    for e in err[1:]:
        d2 = d2 + e * e
    return np.sqrt(d2) if isinstance(d2, np.ndarray) else math.sqrt(d2)


def is_success(err: Sequence[Any], velocity: Sequence[Any], tolerance: float, velocity_tolerance: float) -> Any:
    """Every slider within ``tolerance`` [m] of its goal and slower than
    ``velocity_tolerance`` [m/s]."""
    ok = abs(err[0]) <= tolerance
    for e in err[1:]:
        ok = ok & (abs(e) <= tolerance)
    for v in velocity:
        ok = ok & (abs(v) <= velocity_tolerance)
    return ok


def reward_terms(w: RewardWeights, prev_distance: Any, dist: Any, success: Any, slip: Any, effort: Any,
                 collision: Any = None) -> dict[str, Any]:
    """The dense reward's terms (info["reward_*"]); ``collision`` only on obstacle envs."""
    terms = {"reward_progress": w.progress_weight * (prev_distance - dist),
             "reward_success": w.success_bonus * success,
             "reward_slip": -w.slip_weight * slip,
             "reward_effort": -w.effort_weight * effort}
    if collision is not None:
        terms["reward_collision"] = 0.0 - w.collision_weight * collision
    return terms


def dense_reward(terms: Mapping[str, Any]) -> Any:
    """The flat format's reward: the sum of the terms, in one fixed order."""
    r = terms["reward_progress"] + terms["reward_slip"] + terms["reward_effort"] + terms["reward_success"]
    if "reward_collision" in terms:
        r = r + terms["reward_collision"]
    return r


def goal_reward(achieved_goal: Any, desired_goal: Any) -> np.ndarray:
    """The goal format's reward: minus the Euclidean goal distance [m], over the last
    axis (HER relabels with it: ``compute_reward``)."""
    d = np.linalg.norm(np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal, dtype=np.float64),
                       axis=-1)
    return -d


def friction_margin(touching: Any, ft: Any, fn: Any, mu: float) -> Any:
    """1 - |f_t| / (mu f_n) of a contact, 1 without one (or below FORCE_FLOOR)."""
    if isinstance(fn, np.ndarray):
        ok = touching & (fn > FORCE_FLOOR)
        out = np.ones(fn.shape)
        out[ok] = 1.0 - np.abs(ft[ok]) / (mu * fn[ok])
        return out
    return 1.0 - abs(ft) / (mu * fn) if (touching and fn > FORCE_FLOOR) else 1.0
