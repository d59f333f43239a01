#!/usr/bin/env python
"""Export a training run (or convert a saved agent of format_version 1) as a saved agent

A thin wrapper of ``lm-envs export-policy`` (agents/commands/export_policy.py, installed with the package)."""
from agents.commands.export_policy import main

if __name__ == "__main__":
    main()
