#!/usr/bin/env python
"""Draw a time-optimal contact stroke (baselines.dynamics.rest_to_rest) as PNG: the

A thin wrapper of ``lm-envs plot-profile`` (agents/commands/plot_profile.py, installed with the package)."""
from agents.commands.plot_profile import main

if __name__ == "__main__":
    main()
