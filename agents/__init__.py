"""RL agents for lm_envs: PPO configuration (:mod:`agents.config`), behaviour
cloning (:mod:`agents.bc`) and evaluation with sound statistics
(:mod:`agents.evaluation`). The runnable entry points are in ``scripts/``."""
