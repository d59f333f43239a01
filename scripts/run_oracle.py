#!/usr/bin/env python
"""Run an oracle policy (a planner of `baselines`) on seeded default tasks.

A thin wrapper of ``lm-envs run-oracle`` (agents/commands/run_oracle.py, installed with the package)."""
from agents.commands.run_oracle import main

if __name__ == "__main__":
    main()
