"""lm_envs: Gymnasium environments for the planar locomotion-and-manipulation robots
R1, R2, R3 of Bouyarmane & Kheddar, "Non-Decoupled Locomotion and Manipulation
Planning for Low-Dimensional Systems", J. Intell. Robot. Syst. 91 (2018), backed by
Pymunk physics.

Importing the package registers ``LMRobot-R1-v0``, ``LMRobot-R2-v0`` and
``LMRobot-R3-v0``, and their obstacle tasks ``LMRobot-R1-Obstacles-v0``,
``LMRobot-R2-Obstacles-v0`` and ``LMRobot-R3-Obstacles-v0`` (the same envs with
``obstacles="random"``: a seeded, solvable layout of 1-3 circles per reset).
"""
from __future__ import annotations

from gymnasium.envs.registration import register, registry

from lm_envs.task import DEFAULT_TOLERANCE, DEFAULT_VELOCITY_TOLERANCE, SLIP_EVENT, TaskConfig
from lm_envs.obstacles import MAX_OBSTACLES, ObstacleLayout
from lm_envs.observation import decode_observation, obs_fields
from lm_envs.params import RobotParams
from lm_envs.robot import Mode, RobotModel
from lm_envs.robots import R1Env, R2Env, R3Env

__all__ = ["Mode", "RobotParams", "RobotModel", "decode_observation", "obs_fields",
           "R1Env", "R2Env", "R3Env", "ENV_IDS", "OBSTACLE_ENV_IDS", "MAX_EPISODE_STEPS", "MAX_OBSTACLES",
           "ObstacleLayout", "DEFAULT_TOLERANCE",
           "DEFAULT_VELOCITY_TOLERANCE", "SLIP_EVENT", "TaskConfig"]
__version__ = "0.1.0"

# Long enough for the slowest oracle (bracket) to finish every default task (README).
MAX_EPISODE_STEPS = {"R1": 1500, "R2": 1500, "R3": 4000}
ENV_IDS = tuple(f"LMRobot-{r}-v0" for r in ("R1", "R2", "R3"))
OBSTACLE_ENV_IDS = tuple(f"LMRobot-{r}-Obstacles-v0" for r in ("R1", "R2", "R3"))

for _robot, _cls, _vec in (("R1", "R1Env", "R1VectorEnv"), ("R2", "R2Env", "R2VectorEnv"),
                          ("R3", "R3Env", "R3VectorEnv")):
    _id = f"LMRobot-{_robot}-v0"
    if _id not in registry:
        register(id=_id, entry_point=f"lm_envs.robots:{_cls}",
                 vector_entry_point=f"lm_envs.vector:{_vec}", max_episode_steps=MAX_EPISODE_STEPS[_robot])
    _id = f"LMRobot-{_robot}-Obstacles-v0"
    if _id not in registry:
        register(id=_id, entry_point=f"lm_envs.robots:{_cls}", kwargs={"obstacles": "random"},
                 vector_entry_point=f"lm_envs.vector:{_vec}", max_episode_steps=MAX_EPISODE_STEPS[_robot])
