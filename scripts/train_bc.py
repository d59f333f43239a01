#!/usr/bin/env python
"""Behaviour cloning (plus DAgger) of an oracle into an SB3 ActorCriticPolicy.

A thin wrapper of ``lm-envs train-bc`` (agents/commands/train_bc.py, installed with the package)."""
from agents.commands.train_bc import main

if __name__ == "__main__":
    main()
