#!/usr/bin/env python
"""Run a benchmark sweep on Ray Tune (agents.sweep): every training run a trial,

A thin wrapper of ``lm-envs sweep`` (agents/commands/sweep.py, installed with the package)."""
from agents.commands.sweep import main

if __name__ == "__main__":
    main()
