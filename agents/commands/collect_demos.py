#!/usr/bin/env python
"""Record oracle episodes as a Minari dataset (agents.demos.collect).

    python scripts/collect_demos.py --env LMRobot-R3-v0 --episodes 200          # the feedback oracle
    python scripts/collect_demos.py --env LMRobot-R1-v0 --method stroke --episodes 200

The dataset id is lm_envs/<robot>/oracle-<method>-v0 (or --dataset-id); Minari
stores it under $MINARI_DATASETS_PATH (default ~/.minari/datasets). Episode k uses
reset(seed=seed0 + k).
"""
from __future__ import annotations

import argparse

import lm_envs  # noqa: F401
from agents.demos import DEMO_SEED0, collect
from baselines import ORACLE_METHODS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--method", default="feedback", choices=list(ORACLE_METHODS),
                    help="the oracle (feedback: the behaviour-cloning expert)")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed0", type=int, default=DEMO_SEED0,
                    help="first task seed (default: task set 10, apart from the evaluation sets)")
    ap.add_argument("--dataset-id", default=None)
    args = ap.parse_args()
    ds = collect(args.env, args.method, args.episodes, args.seed0, args.dataset_id)
    print(f"dataset {ds.spec.dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps")


if __name__ == "__main__":
    main()
