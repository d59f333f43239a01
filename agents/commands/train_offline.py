#!/usr/bin/env python
"""Offline RL with d3rlpy on a teachers' dataset (the ``offline`` extra): a command line
over :func:`agents.offline.train_offline`.

    lm-envs train-offline --algo iql --dataset lm_envs/R1/feedback-expert-v0 --steps 20000 --seed 0
    lm-envs evaluate --env LMRobot-R1-v0 --policies "agent:runs/offline/R1/iql-feedback-expert/seed*"

Writes a saved agent to ``<out>/<robot family>/<algo>-<dataset kind>/seed<k>`` (the
actor in this project's format, checked against d3rlpy's own actions).
"""
from __future__ import annotations

import argparse
import json

from agents.offline import OFFLINE_ALGOS, OfflineConfig, offline_run_dir, train_offline


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", choices=list(OFFLINE_ALGOS), required=True)
    ap.add_argument("--dataset", required=True, help="a Minari dataset id of agents.datasets (lm-envs collect --list)")
    ap.add_argument("--steps", type=int, default=20_000, help="gradient steps")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch-size", type=int, default=256)
    ap.add_argument("--obs-clip", type=float, default=None,
                    help="the saved agent clips its normalised observations at +-this (default: no clip, as d3rlpy)")
    ap.add_argument("--raw", action="store_true", help="learn on the raw env interface, not PPO's agent interface")
    ap.add_argument("--out", default="runs/offline", help="root of the saved agents")
    args = ap.parse_args()
    try:
        cfg = OfflineConfig(algo=args.algo, dataset_id=args.dataset, steps=args.steps, seed=args.seed,
                            batch_size=args.batch_size, interface=not args.raw, obs_clip=args.obs_clip)
    except ValueError as err:
        ap.error(str(err))
    out = offline_run_dir(args.out, cfg)
    summary = train_offline(cfg, out)
    summary.pop("agent")
    print(json.dumps({**summary, "out": out}, indent=1))


if __name__ == "__main__":
    main()
