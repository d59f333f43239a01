#!/usr/bin/env python
"""Record oracle episodes as a Minari dataset (agents.demos.collect).

A thin wrapper of ``lm-envs collect-demos`` (agents/commands/collect_demos.py, installed with the package)."""
from agents.commands.collect_demos import main

if __name__ == "__main__":
    main()
