#!/usr/bin/env python
"""Behaviour cloning of an oracle Minari dataset into an SB3 ActorCriticPolicy.

    python scripts/collect_demos.py --env LMRobot-R1-v0 --episodes 200
    python scripts/train_bc.py --env LMRobot-R1-v0 --out runs/bc/R1/policy.zip

The policy has PPO's architecture (agents/hyperparams/ppo.yml) so that
`scripts/train_ppo.py --bc-warmstart runs/bc/R1/policy.zip` can start from it.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import minari
import numpy as np

import lm_envs  # noqa: F401
from agents.bc import behaviour_clone, save_bc
from agents.config import load_hyperparams
from lm_envs.observation import robot_name


def load_pairs(dataset_id: str) -> tuple[np.ndarray, np.ndarray]:
    ds = minari.load_dataset(dataset_id)
    obs, act = [], []
    for ep in ds.iterate_episodes():
        obs.append(np.asarray(ep.observations)[:-1])   # observations has one more entry
        act.append(np.asarray(ep.actions))
    return np.concatenate(obs), np.concatenate(act)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--dataset-id", default=None, help="default lm_envs/<robot>/oracle-v0")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="default runs/bc/<robot>/policy.zip")
    args = ap.parse_args()
    robot = robot_name(args.env)
    obs, act = load_pairs(args.dataset_id or f"lm_envs/{robot}/oracle-v0")
    env = gym.make(args.env)
    hp = load_hyperparams(args.env)
    print(f"behaviour cloning on {len(obs)} pairs")
    res = behaviour_clone(obs, act, env.observation_space, env.action_space,
                          hp["ppo"].get("policy_kwargs"), epochs=args.epochs, seed=args.seed)
    out = args.out or f"runs/bc/{robot}/policy.zip"
    save_bc(res, out)
    print(f"saved {out}")


if __name__ == "__main__":
    main()
