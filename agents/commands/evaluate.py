#!/usr/bin/env python
"""Evaluate oracles, a random policy and learned agents on the same seeded tasks.

    python scripts/evaluate.py --env LMRobot-R1-v0 --policies oracle:stroke random \
        "agent:runs/LMRobot-R1-v0/ppo/seed*" --tasks 100 --out results/R1

Policy specs (agents.policies): oracle:<method> (baselines.ORACLE_METHODS), random, and
agent:<path or glob> for saved agents and training run directories (ppo:/bc: check
the recorded algo); each directory a glob matches is one training seed of its
group. Every spec is loaded and checked before any episode runs. Every policy runs
tasks reset(seed=task_set * 100000 + k), k < --tasks; learned agents see the env
through the wrappers recorded in their agent.json and act deterministically (the
mean action; --sampled adds rows with sampled actions for the agents whose policy
samples: PPO, SAC, the clones; not TD3 actors).

Writes <out>/results.md (agents.report.results_table: success IQM over training
seeds with 95 % stratified-bootstrap CIs, oracle-normalised score, time relative to
the first oracle, slip events, mode switches; success by goal direction),
<out>/episodes.csv, the plots and, with --video, a side-by-side GIF of task 0.
``--cache DIR`` keeps every policy's episodes (agents.evaluation.cached_episodes): the
same command with one more training seed runs only that seed.
"""
from __future__ import annotations

import argparse
import os
import sys

import gymnasium as gym

import lm_envs  # noqa: F401
from agents.config import episode_limit
from agents.evaluation import cached_episodes, run_episodes, saved_at
from agents.policies import make_agent_env, parse_policy_specs
from agents.report import results_table, side_by_side_gif, write_csv, write_plots


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--policies", nargs="+", default=["oracle:stroke", "random"])
    ap.add_argument("--tasks", type=int, default=100)
    ap.add_argument("--task-set", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=None, help="default: the RL episode limit (agents.config)")
    ap.add_argument("--out", default="runs/eval", help="output directory (default runs/eval; results/ holds only "
                    "what the README cites)")
    ap.add_argument("--trusted", action="store_true", help="also read agents saved only as SB3 pickles (runs of "
                    "older versions): unpickling runs code, so only for files you made yourself")
    ap.add_argument("--video", action="store_true")
    ap.add_argument("--sampled", action="store_true",
                    help="also run every learned agent whose policy samples (PPO, SAC, clones) with sampled actions, as "
                         "extra rows")
    ap.add_argument("--cache", default=None,
                    help="a folder of evaluated episodes: a policy whose files and settings are unchanged is read "
                         "from it instead of run again (e.g. when a training seed joins); no cache with --video")
    args = ap.parse_args()
    try:
        entries = parse_policy_specs(args.policies, args.env, trusted=args.trusted)
    except ValueError as err:
        ap.error(str(err))
    os.makedirs(args.out, exist_ok=True)
    limit = args.max_steps or episode_limit(args.env)
    render = "rgb_array" if args.video else None
    groups, run_dirs, frames = {}, {}, {}
    for entry in entries:
        for sampled in ((False, True) if (args.sampled and entry.agent and entry.agent.stochastic) else (False,)):
            group = entry.group + (" (sampled)" if sampled else "")
            print(f"{entry.name}{' sampled' if sampled else ''}: {args.tasks} tasks", file=sys.stderr, flush=True)
            fr: list = []
            name = entry.name + (" (sampled)" if sampled else "")

            def run(entry=entry, sampled=sampled, name=name, fr=fr) -> list:
                return run_episodes(lambda: make_agent_env(args.env, entry.agent, max_episode_steps=limit,
                                                           render_mode=render, **entry.env_kwargs),
                                    entry.policy, name, args.tasks, args.task_set,
                                    frames=fr if args.video else None, deterministic=not sampled, progress=True)
            where = (os.path.abspath(entry.agent.path), saved_at(entry.agent.path)) if entry.agent is not None else None
            key = [args.env, name, where, entry.env_kwargs, args.tasks, args.task_set, limit, sampled]
            eps = cached_episodes(None if args.video else args.cache, key, run)
            groups.setdefault(group, []).append(eps)
            frames.setdefault(group, fr)
            if entry.agent is not None and os.path.isfile(os.path.join(entry.agent.path, "model.zip")) and not sampled:
                run_dirs.setdefault(group, []).append(entry.agent.path)
    table = results_table(groups, obstacles=bool(gym.spec(args.env).kwargs.get("obstacles") is not None))
    print(table)
    with open(os.path.join(args.out, "results.md"), "w") as fh:
        fh.write(f"{args.env}, {args.tasks} tasks (task set {args.task_set}), episode limit {limit}\n\n{table}\n")
    write_csv(groups, os.path.join(args.out, "episodes.csv"))
    write_plots(groups, args.out, run_dirs)
    if args.video:
        side_by_side_gif([frames[g] for g in groups], os.path.join(args.out, "side_by_side.gif"))
    print(f"wrote {args.out}/results.md, episodes.csv and plots")


if __name__ == "__main__":
    main()
