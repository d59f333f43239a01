#!/usr/bin/env python
"""Export a trained PPO run as a small stand-alone policy (what the demo ships).

    python scripts/export_policy.py runs/LMRobot-R3-v0/ppo_bc/seed0 agents/pretrained/LMRobot-R3-v0/policy.zip

Writes the SB3 ActorCriticPolicy (no optimiser state) and the run's observation
statistics beside it (policy.zip.obs_rms.npz) and its agent.json (the env wrappers
it acts through: policy.zip.agent.json), the format of agents.bc.save_bc;
load it with agents.bc.load_bc (also `scripts/evaluate.py --policies bc:<path>`).
"""
from __future__ import annotations

import argparse
import os
import pickle

from stable_baselines3 import PPO

from agents.bc import BCResult, save_bc
from agents.config import agent_spec


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", help="a train_ppo.py run directory (model.zip, vecnormalize.pkl)")
    ap.add_argument("out", help="policy.zip to write")
    args = ap.parse_args()
    model = PPO.load(os.path.join(args.run_dir, "model.zip"), device="cpu")
    with open(os.path.join(args.run_dir, "vecnormalize.pkl"), "rb") as fh:
        rms = pickle.load(fh).obs_rms
    spec = agent_spec(args.run_dir)      # the agent keeps the env wrappers it was trained with
    save_bc(BCResult(model.policy, rms, []), args.out, spec.get("env"), spec.get("env_wrapper"))
    print(f"wrote {args.out} ({model.num_timesteps:,} training steps)")


if __name__ == "__main__":
    main()
