#!/usr/bin/env python
"""The main demo: the R3 oracle against the shipped learned agent, on the same tasks.

A thin wrapper of ``lm-envs demo`` (agents/commands/demo.py, installed with the package)."""
from agents.commands.demo import main

if __name__ == "__main__":
    main()
