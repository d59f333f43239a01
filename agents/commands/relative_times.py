#!/usr/bin/env python
"""Time-to-goal of recorded policies relative to an oracle run now on the same tasks.

    python scripts/relative_times.py --env LMRobot-R1-v0 \
        --episodes results/benchmark/report/LMRobot-R1-v0/episodes.csv --reference dynamic

Reads an ``episodes.csv`` of scripts/evaluate.py or a sweep report (the deterministic
rows), runs the reference oracle on the task seeds it lists (the dynamic oracle in
torque control, the others in mode control) and prints, per policy group, success,
time-to-goal, the time relative to the reference on the tasks both solve, slip events
and mode switches. ``--out`` also writes the table and the reference's episodes.
"""
from __future__ import annotations

import argparse
import os
import sys

import gymnasium as gym

import lm_envs  # noqa: F401
from agents.evaluation import run_episodes
from agents.report import read_episodes, relative_table, write_csv
from baselines import ORACLE_METHODS, make_oracle, oracle_env_kwargs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", required=True, help="the env id the episodes were recorded on")
    ap.add_argument("--episodes", nargs="+", required=True, help="episodes.csv files (their rows are pooled)")
    ap.add_argument("--reference", default="dynamic", choices=list(ORACLE_METHODS))
    ap.add_argument("--out", default=None, help="a folder for relative.md and the reference's episodes.csv")
    ap.add_argument("--per-seed", action="store_true", help="a row per training seed as well as per group")
    args = ap.parse_args()
    policies: dict = {}
    for path in args.episodes:
        if not os.path.isfile(path):
            ap.error(f"no such file: {path}")
        policies.update(read_episodes(path))
    seeds = sorted({e.seed for eps in policies.values() for e in eps})
    print(f"oracle:{args.reference} on {len(seeds)} tasks", file=sys.stderr, flush=True)
    oracle = make_oracle(args.env, args.reference)
    reference = run_episodes(lambda: gym.make(args.env, **oracle_env_kwargs(args.reference)), oracle,
                             f"oracle:{args.reference}", seeds=seeds)
    policies.pop(f"oracle:{args.reference}", None)
    table = relative_table(reference, policies)
    if args.per_seed:
        table += "\n\nPer training seed:\n\n" + relative_table(reference, policies, per_seed=True)
    print(table)
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "relative.md"), "w") as fh:
            fh.write(f"{args.env}: {len(seeds)} tasks, reference oracle:{args.reference} (run now); the other rows "
                     f"from {', '.join(args.episodes)}\n\n{table}\n")
        write_csv({reference[0].policy: [reference]}, os.path.join(args.out, "reference_episodes.csv"))
        print(f"wrote {args.out}/relative.md", file=sys.stderr)


if __name__ == "__main__":
    main()
