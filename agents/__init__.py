"""RL agents for lm_envs: PPO configuration (:mod:`agents.config`), behaviour
cloning (:mod:`agents.bc`), PPO anchored to a clone (:mod:`agents.anchored_ppo`) and evaluation with sound statistics
(:mod:`agents.evaluation`). The runnable entry points are in ``scripts/``."""
