"""Analytic planners of Bouyarmane & Kheddar (2018) as oracle policies for lm_envs.

* :mod:`baselines.kinematics`: stratified fields, Lie brackets, exact flows (Sec. 4).
* :mod:`baselines.planner`: kinematic BVP planners, ``method="stroke"`` and
  ``method="bracket"`` (Philip Hall, corrected by ERRATA.md).
* :mod:`baselines.executor`: one closed-loop executor for every plan.
* :func:`make_oracle`: an SB3-style policy over the envs' contact-mode actions.
"""
from baselines.executor import Executor
from baselines.oracle import ORACLE_METHODS, OraclePolicy, make_oracle
from baselines.planner import KinematicPlanner, Plan, Primitive

__all__ = ["Executor", "KinematicPlanner", "ORACLE_METHODS", "OraclePolicy", "Plan", "Primitive", "make_oracle"]
