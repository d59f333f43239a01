#!/usr/bin/env python
"""Trace one episode of an agent, step by step, next to the feedback oracle's label.

A thin wrapper of ``lm-envs trace-episode`` (agents/commands/trace_episode.py, installed with the package)."""
from agents.commands.trace_episode import main

if __name__ == "__main__":
    main()
