#!/usr/bin/env python
"""Env steps/s per robot and control mode, against the raw Pymunk cost of the

A thin wrapper of ``lm-envs benchmark-envs`` (agents/commands/benchmark_envs.py, installed with the package)."""
from agents.commands.benchmark_envs import main

if __name__ == "__main__":
    main()
