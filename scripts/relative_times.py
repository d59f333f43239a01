#!/usr/bin/env python
"""Time-to-goal of recorded policies relative to an oracle run now on the same tasks.

A thin wrapper of ``lm-envs relative-times`` (agents/commands/relative_times.py, installed with the package)."""
from agents.commands.relative_times import main

if __name__ == "__main__":
    main()
