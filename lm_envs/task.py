"""The task layer: the task's keywords (:class:`TaskConfig`), and the rules of one
robot's step: success, goal distance, reward terms, reward and the friction margin.

The rules are plain functions of floats that :mod:`lm_envs._task_rows` compiles into
the step of every env, single or batched (a single env is a batch of one), so they
are written once and run once per robot. Changing a reward term or the success rule
here changes every env; the rollout hashes record the result. (numba caches compiled
code by the file it was compiled from: :mod:`lm_envs._jit` clears the cache whenever
a source of the compiled step, this file among them, changes.)
"""
from __future__ import annotations

import math
from collections.abc import Sequence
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


def distance(err: Sequence[float]) -> float:
    """The Euclidean goal distance [m] of the per-slider errors (goal minus position)."""
    d2 = err[0] * err[0]
    for j in range(1, len(err)):
        d2 = d2 + err[j] * err[j]
    return math.sqrt(d2)


def is_success(err: Sequence[float], velocity: Sequence[float], tolerance: float, velocity_tolerance: float) -> bool:
    """Every slider within ``tolerance`` [m] of its goal and slower than
    ``velocity_tolerance`` [m/s]."""
    ok = abs(err[0]) <= tolerance
    for j in range(1, len(err)):
        ok = ok and abs(err[j]) <= tolerance
    for j in range(len(velocity)):
        ok = ok and abs(velocity[j]) <= velocity_tolerance
    return ok


def reward_terms(w: Sequence[float], prev_distance: float, dist: float, success: bool, slip: float,
                 effort: float) -> tuple[float, float, float, float]:
    """The dense reward's terms info["reward_progress"], ["reward_success"],
    ["reward_slip"] and ["reward_effort"] for the weights ``w`` (progress, success,
    slip, effort: :data:`REWARD_KWARGS`' order)."""
    return w[0] * (prev_distance - dist), w[1] * success, -w[2] * slip, -w[3] * effort


def dense_reward(progress: float, success: float, slip: float, effort: float) -> float:
    """The flat format's reward: the sum of the terms, in one fixed order (obstacle
    envs add :func:`collision_term`)."""
    return progress + slip + effort + success


def collision_term(weight: Any, collision: Any) -> Any:
    """info["reward_collision"] of obstacle envs: minus ``weight`` on a step with a
    robot-obstacle contact (floats or arrays)."""
    return 0.0 - weight * collision


def goal_reward(achieved_goal: Any, desired_goal: Any) -> np.ndarray:
    """The goal format's reward: minus the Euclidean goal distance [m], over the last
    axis (HER relabels with it: ``compute_reward``)."""
    d = np.linalg.norm(np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal, dtype=np.float64),
                       axis=-1)
    return -d


def friction_margin(touching: bool, ft: float, fn: float, mu: float) -> float:
    """1 - |f_t| / (mu f_n) of a contact, 1 without one (or below FORCE_FLOOR)."""
    return 1.0 - abs(ft) / (mu * fn) if (touching and fn > FORCE_FLOOR) else 1.0
