#!/usr/bin/env python
"""Behaviour cloning (plus DAgger) of the oracle into an SB3 ActorCriticPolicy.

    python scripts/collect_demos.py --env LMRobot-R1-v0 --markov --episodes 200
    python scripts/train_bc.py --env LMRobot-R1-v0 --out runs/bc/R1/policy.zip
    python scripts/train_bc.py --env LMRobot-R1-v0 --dagger 0      # plain BC

The expert is the stroke oracle as a state-feedback law (``--expert markov``,
make_oracle(markov=True)): a function of the observation, which a Markov clone can
copy and which labels any state DAgger visits consistently. ``--expert plan`` is
the plan-following oracle (hidden plan state; the clones of sessions 2-3).
Starts from the Minari dataset of the expert (lm_envs/<robot>/oracle-markov-v0,
or oracle-v0 for plan), then runs --dagger iterations of DAgger with the same
expert as labeller (agents.bc.dagger). The
policy has PPO's architecture and acts through PPO's env_wrapper (agent
interface; agents/hyperparams/ppo.yml, saved as policy.zip.agent.json), so that
`scripts/train_ppo.py --bc-warmstart runs/bc/R1/policy.zip` can start from it.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import gymnasium as gym
import minari
import numpy as np
import torch

import lm_envs  # noqa: F401
from agents.bc import dagger, save_bc
from agents.config import DEFAULT_HYPERPARAMS, episode_limit, load_hyperparams
from agents.wrappers import AgentInterface
from baselines import make_oracle
from lm_envs.observation import robot_name

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from collect_demos import default_dataset_id  # noqa: E402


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
    ap.add_argument("--dataset-id", default=None,
                    help="default: the expert's dataset (collect_demos.default_dataset_id)")
    ap.add_argument("--expert", default="markov", choices=["markov", "plan"],
                    help="the stroke oracle as a feedback law, or plan-following (--method)")
    ap.add_argument("--method", default="stroke", choices=["stroke", "bracket"], help="the plan expert's planner")
    ap.add_argument("--epochs", type=int, default=150, help="epochs of the first (BC) fit")
    ap.add_argument("--dagger", type=int, default=4, help="DAgger iterations (0: plain BC)")
    ap.add_argument("--dagger-episodes", type=int, default=50, help="learner episodes per iteration")
    ap.add_argument("--refit-epochs", type=int, default=50, help="epochs of each DAgger refit")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="default runs/bc/<robot>/policy.zip")
    ap.add_argument("--conf-file", default=DEFAULT_HYPERPARAMS,
                    help="PPO hyperparameters: the clone gets PPO's network and env_wrapper (agent interface)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    robot = robot_name(args.env)
    markov = args.expert == "markov"
    if markov and args.method != "stroke":
        ap.error("--expert markov is the stroke oracle; use --expert plan with --method bracket")
    obs, act = load_pairs(args.dataset_id or default_dataset_id(args.env, markov))
    limit = episode_limit(args.env)

    def make_env() -> gym.Env:
        return gym.make(args.env, max_episode_steps=limit)

    hp = load_hyperparams(args.env, args.conf_file)
    interface = AgentInterface(args.env, hp["env_wrapper"])
    print(f"expert: {args.method} oracle{' (markov)' if markov else ''}; behaviour cloning on {len(obs)} demonstrated pairs, then {args.dagger} DAgger iterations; "
          f"agent interface {hp['env_wrapper'] or 'raw env'}")
    t0 = time.time()
    res = dagger(make_env, make_oracle(args.env, args.method, markov=markov), obs, act, iterations=args.dagger,
                 episodes=args.dagger_episodes, epochs=args.epochs, refit_epochs=args.refit_epochs,
                 policy_kwargs=hp["ppo"].get("policy_kwargs"), seed=args.seed, interface=interface)
    out = args.out or f"runs/bc/{robot}/policy.zip"
    save_bc(res.result, out, args.env, hp["env_wrapper"])
    with open(os.path.join(os.path.dirname(out) or ".", "bc_log.json"), "w") as fh:
        json.dump({"expert": args.expert, "method": args.method, "pairs": len(res.observations), "wall_time_s": time.time() - t0,
                   "history": res.history, "losses": res.result.losses}, fh, indent=1)
    print(f"saved {out} ({len(res.observations)} pairs, {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
