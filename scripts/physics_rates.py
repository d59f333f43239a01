#!/usr/bin/env python
"""The accuracy-cost curve of the physics rate and the solver iterations: for each

A thin wrapper of ``lm-envs physics-rates`` (agents/commands/physics_rates.py, installed with the package)."""
from agents.commands.physics_rates import main

if __name__ == "__main__":
    main()
