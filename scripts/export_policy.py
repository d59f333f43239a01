#!/usr/bin/env python
"""Export a training run as a saved agent (the format of agents.policies; what the demo ships).

    python scripts/export_policy.py runs/LMRobot-R3-v0/ppo/seed0 agents/pretrained/LMRobot-R3-v0

Writes the SB3 policy without optimiser state, the run's observation statistics
and agent.json (algo, env, env_wrapper, episode limit, training steps, provenance);
load it with ``agents.load_policy``, evaluate it with
``scripts/evaluate.py --policies agent:<dir>``.
"""
from __future__ import annotations

import argparse

from agents.policies import load_policy, save_policy


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", help="a training run directory (model.zip, vecnormalize.pkl, agent.json)")
    ap.add_argument("out", help="directory of the saved agent")
    args = ap.parse_args()
    run = load_policy(args.run_dir)
    from stable_baselines3 import PPO
    steps = PPO.load(f"{args.run_dir}/model.zip", device="cpu").num_timesteps
    save_policy(args.out, run.policy, run.obs_rms, run.algo, run.env_id, run.env_wrapper,
                run.meta.get("max_episode_steps"), env_kwargs=run.meta.get("env_kwargs"), timesteps=steps,
                source=args.run_dir)
    print(f"wrote {args.out} ({steps:,} training steps)")


if __name__ == "__main__":
    main()
