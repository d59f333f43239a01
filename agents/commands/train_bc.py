#!/usr/bin/env python
"""Behaviour cloning (plus DAgger) of an oracle into an SB3 ActorCriticPolicy.

    python scripts/collect_demos.py --env LMRobot-R1-v0 --episodes 200
    python scripts/train_bc.py --env LMRobot-R1-v0 --out runs/bc/R1
    python scripts/train_bc.py --env LMRobot-R1-v0 --dagger 0      # plain BC

    python scripts/train_bc.py --env LMRobot-R1-v0 --expert dynamic --demos 1000 --dagger 0   # torque control

The default expert is the feedback oracle (make_oracle(env, "feedback")): a function
of the observation, which a Markov clone can copy and which labels any state DAgger
visits consistently. Starts from the expert's Minari dataset
(lm_envs/<robot>/<expert>-expert-v0), or --demos oracle episodes collected in memory,
then runs --dagger iterations of DAgger with the same expert as labeller
(agents.bc.dagger; --replan: its fresh plan from each visited state). The clone acts
in the expert's control (the dynamic oracle's: torque), has PPO's network and acts
through PPO's env_wrapper for that control (the agent interface of ppo.yml), so that
``scripts/train_ppo.py --bc-warmstart runs/bc/R1`` can start from it. Writes a saved
agent (agents.policies) and its bc_log.json.
"""
from __future__ import annotations

import argparse
import json
import os
import time

import torch

import lm_envs  # noqa: F401
from agents.bc import clone_oracle, clone_setup, save_bc
from agents.config import DEFAULT_HYPERPARAMS, episode_limit
from agents.demos import default_dataset_id, load_pairs, oracle_pairs
from baselines import ORACLE_METHODS
from lm_envs.observation import robot_name


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--expert", default="feedback", choices=list(ORACLE_METHODS), help="the oracle to imitate")
    ap.add_argument("--dataset-id", default=None, help="default: the expert's dataset (agents.demos)")
    ap.add_argument("--demos", type=int, default=None,
                    help="collect this many oracle episodes in memory instead of loading a dataset")
    ap.add_argument("--epochs", type=int, default=150, help="epochs of the first (BC) fit")
    ap.add_argument("--dagger", type=int, default=4, help="DAgger iterations (0: plain BC)")
    ap.add_argument("--dagger-episodes", type=int, default=50, help="learner episodes per iteration")
    ap.add_argument("--refit-epochs", type=int, default=50, help="epochs of each DAgger refit")
    ap.add_argument("--replan", action="store_true",
                    help="DAgger labels: the oracle planned afresh from each visited state (oracle.label)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="saved agent directory (default runs/bc/<robot>)")
    ap.add_argument("--conf-file", default=DEFAULT_HYPERPARAMS,
                    help="PPO hyperparameters: the clone gets PPO's network and env_wrapper (agent interface)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    if args.demos is not None and (args.demos < 1 or args.dataset_id):
        ap.error("--demos needs a count >= 1 and no --dataset-id")
    if args.demos:
        obs, act = oracle_pairs(args.env, args.expert, args.demos)
    else:
        obs, act = load_pairs(args.dataset_id or default_dataset_id(args.env, args.expert))
    limit = episode_limit(args.env)
    env_kwargs, hp = clone_setup(args.env, args.expert, args.conf_file)
    print(f"expert: {args.expert} oracle; behaviour cloning on {len(obs)} demonstrated pairs, then {args.dagger} "
          f"DAgger iterations; agent interface {hp['env_wrapper'] or 'raw env'}")
    t0 = time.time()
    res = clone_oracle(args.env, obs, act, args.expert, args.dagger, args.dagger_episodes, args.epochs,
                       args.refit_epochs, args.seed, args.conf_file, replan=args.replan)
    out = args.out or f"runs/bc/{robot_name(args.env)}"
    save_bc(res.result, out, args.env, hp["env_wrapper"], limit, expert=args.expert, pairs=len(res.observations),
            env_kwargs=env_kwargs)
    with open(os.path.join(out, "bc_log.json"), "w") as fh:
        json.dump({"expert": args.expert, "pairs": len(res.observations), "wall_time_s": time.time() - t0,
                   "history": res.history, "losses": res.result.losses}, fh, indent=1)
    print(f"saved {out} ({len(res.observations)} pairs, {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()
