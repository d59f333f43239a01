#!/usr/bin/env python
"""Evaluate oracles, a random policy and learned agents on the same seeded tasks.

A thin wrapper of ``lm-envs evaluate`` (agents/commands/evaluate.py, installed with the package)."""
from agents.commands.evaluate import main

if __name__ == "__main__":
    main()
