"""Analytic planners of Bouyarmane & Kheddar (2018) as oracle policies for lm_envs.

* :mod:`baselines.kinematics`: stratified fields, Lie brackets, exact flows (Sec. 4).
* :mod:`baselines.planner`: kinematic BVP planners, ``method="stroke"`` and
  ``method="bracket"`` (Philip Hall, corrected by ERRATA.md).
* :mod:`baselines.executor`: one closed-loop executor for every kinematic plan.
* :mod:`baselines.geometric`: the geometric planner among obstacles (Sec. 3, OMPL and
  the reduction property).
* :mod:`baselines.dynamics`: contact dynamics and time-optimal strokes (Sec. 5).
* :mod:`baselines.dynamic`: the torque-level oracle built on them.
* :func:`make_oracle`: an SB3-style policy over the envs' own actions (contact modes,
  or torques for ``method="dynamic"``).
"""
from baselines.executor import Executor
from baselines.geometric import GeometricPlanner
from baselines.oracle import (ORACLE_CONTROL, ORACLE_METHODS, BatchedOracle, DynamicOracle, GeometricOracle, OraclePolicy,
                              make_oracle, oracle_env_kwargs)
from baselines.planner import KinematicPlanner, Plan, Primitive

__all__ = ["BatchedOracle", "DynamicOracle", "Executor", "GeometricOracle", "GeometricPlanner", "KinematicPlanner", "ORACLE_CONTROL", "ORACLE_METHODS", "OraclePolicy",
           "Plan", "Primitive", "make_oracle", "oracle_env_kwargs"]
