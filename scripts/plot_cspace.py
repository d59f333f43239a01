#!/usr/bin/env python
"""Configuration-space figures of paper Sec. 3 with obstacles, as PNG.

A thin wrapper of ``lm-envs plot-cspace`` (agents/commands/plot_cspace.py, installed with the package)."""
from agents.commands.plot_cspace import main

if __name__ == "__main__":
    main()
