#!/usr/bin/env python
"""Offline RL (d3rlpy BC, IQL, TD3+BC, CQL) on a teachers' dataset.

A thin wrapper of ``lm-envs train-offline`` (agents/commands/train_offline.py, installed with the package)."""
from agents.commands.train_offline import main

if __name__ == "__main__":
    main()
