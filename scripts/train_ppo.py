#!/usr/bin/env python
"""Train PPO (stable-baselines3, CPU) on an lm_envs task: a command line over

A thin wrapper of ``lm-envs train-ppo`` (agents/commands/train_ppo.py, installed with the package)."""
from agents.commands.train_ppo import main

if __name__ == "__main__":
    main()
