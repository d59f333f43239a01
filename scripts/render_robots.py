#!/usr/bin/env python
"""Render the picture of each robot committed under docs/ (docs/r1.png, r2.png, r3.png).

A thin wrapper of ``lm-envs render-robots`` (agents/commands/render_robots.py, installed with the package)."""
from agents.commands.render_robots import main

if __name__ == "__main__":
    main()
