#!/usr/bin/env python
"""Evaluate oracles, a random policy and trained models on the same seeded tasks.

    python scripts/evaluate.py --env LMRobot-R1-v0 --policies oracle:stroke random \
        "ppo:runs/LMRobot-R1-v0/ppo/seed*" bc:runs/bc/R1/policy.zip --tasks 100 --out results/R1

Policy specs: oracle:<stroke|bracket|markov>, random, bc:<policy.zip or glob>, ppo:<run dir or glob>
(each matching run dir is one training seed; its model.zip and vecnormalize.pkl are
used, and the env wrappers listed in its agent.json; each policy.zip a bc glob matches
is one training seed of a clone, with its own agent.json). Every policy runs tasks
reset(seed=task_set * 100000 + k), k < --tasks.
Learned policies act deterministically (the mean action); --sampled adds rows with
sampled actions. The table gives per policy the success IQM over training seeds with a 95 %
stratified-bootstrap CI, the same for the oracle-normalised score (success - random) /
(oracle - random) (the first oracle listed; random = 0 unless `random` is evaluated), and
the episode metrics; a second table splits success by goal direction. Writes <out>/results.md (table), <out>/episodes.csv, plots (success vs goal
distance, time-to-goal relative to the first oracle, learning curves of PPO runs)
and, with --video, a side-by-side GIF of task 0.
"""
from __future__ import annotations

import argparse
import csv
import glob
import os
import pickle
import sys

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401
from agents.config import episode_limit, make_agent_env
from agents.evaluation import RandomPolicy, oracle_normalised, run_episodes, stratified_bootstrap_ci, summarise


def build(spec: str, env_id: str, seed: int = 0) -> list[tuple[str, object, str | None]]:
    """[(name, policy, agent path)] for one spec; a ppo glob gives one entry per seed.
    The agent path (PPO run dir, BC policy file) holds the agent's env wrappers."""
    kind, _, arg = spec.partition(":")
    if kind == "oracle":
        from baselines import make_oracle
        method = arg or "stroke"
        if method == "markov":     # the stroke oracle as a state-feedback law (the BC expert)
            return [("oracle:markov", make_oracle(env_id, "stroke", markov=True), None)]
        if method not in ("stroke", "bracket"):
            raise SystemExit(f"unknown oracle {method!r}; use oracle:stroke, oracle:bracket or oracle:markov")
        return [(f"oracle:{method}", make_oracle(env_id, method), None)]
    if kind == "random":
        return [("random", RandomPolicy(gym.make(env_id).action_space, seed), None)]
    if kind == "bc":
        from agents.bc import load_bc
        paths = sorted(glob.glob(arg))
        if not paths:
            raise SystemExit(f"no policy matches {arg!r}")
        if len(paths) == 1:
            return [("bc", load_bc(paths[0]), paths[0])]
        # several clones (training seeds of one recipe): one group, named by directory
        return [(f"bc:{os.path.dirname(p) or p}", load_bc(p), p) for p in paths]
    if kind == "ppo":
        from stable_baselines3 import PPO

        from agents.bc import NormalisedPolicy
        runs = sorted(d for d in glob.glob(arg) if os.path.exists(os.path.join(d, "model.zip")))
        if not runs:
            raise SystemExit(f"no run directory with model.zip matches {arg!r}")
        out = []
        for d in runs:
            model = PPO.load(os.path.join(d, "model.zip"), device="cpu")
            rms = None
            vn = os.path.join(d, "vecnormalize.pkl")
            if os.path.exists(vn):
                with open(vn, "rb") as fh:
                    rms = pickle.load(fh).obs_rms
            tag = os.path.basename(os.path.dirname(os.path.normpath(d)))       # e.g. ppo, ppo_bc
            out.append((f"{tag}:{os.path.basename(os.path.normpath(d))}", NormalisedPolicy(model.policy, rms), d))
        return out
    raise SystemExit(f"unknown policy spec {spec!r}; use oracle:<method>, random, bc:<path>, ppo:<glob>")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--policies", nargs="+", default=["oracle:stroke", "random"])
    ap.add_argument("--tasks", type=int, default=100)
    ap.add_argument("--task-set", type=int, default=0)
    ap.add_argument("--max-steps", type=int, default=None, help="default: the RL episode limit of ppo.yml")
    ap.add_argument("--out", default="results")
    ap.add_argument("--video", action="store_true")
    ap.add_argument("--sampled", action="store_true",
                    help="also run every learned policy with sampled (stochastic) actions, as extra rows")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    limit = args.max_steps or episode_limit(args.env)
    render = "rgb_array" if args.video else None

    def env_maker(agent_path: str | None):
        """The task env; a learned agent sees it through its training wrappers (agent.json)."""
        return lambda: make_agent_env(args.env, agent_path, max_episode_steps=limit, render_mode=render)

    groups: dict[str, list] = {}
    runs: dict[str, list] = {}
    frames: dict[str, list] = {}
    for spec in args.policies:
        for name, policy, agent_path in build(spec, args.env):
            run_dir = agent_path if agent_path and os.path.isdir(agent_path) else None
            # training seeds pool: of one run tag (ppo) or of one clone glob (bc)
            group = name.split(":")[0] if (run_dir or name.startswith("bc:")) else name
            for sampled in ((False, True) if (args.sampled and agent_path) else (False,)):
                fr: list = []
                g = group + " (sampled)" if sampled else group
                print(f"{name}{' sampled' if sampled else ''}: {args.tasks} tasks", file=sys.stderr, flush=True)
                eps = run_episodes(env_maker(agent_path), policy, name + (" (sampled)" if sampled else ""),
                                   args.tasks, args.task_set,
                                   frames=fr if args.video else None, deterministic=not sampled)
                groups.setdefault(g, []).append(eps)
                if run_dir and not sampled:
                    runs.setdefault(g, []).append(run_dir)
                frames.setdefault(g, fr)

    # ------------------------------------------------------------- table + csv
    oracle_name = next((g for g in groups if g.startswith("oracle")), None)
    oracle_eps = groups[oracle_name][0] if oracle_name else None
    oracle_rate = float(np.mean([e.success for e in oracle_eps])) if oracle_eps is not None else float("nan")
    random_rate = float(np.mean([e.success for e in groups["random"][0]])) if "random" in groups else 0.0
    lines = ["| policy | seeds | success IQM [95 % CI] | oracle-normalised IQM [95 % CI] | final distance [m] | "
             "time-to-goal [s] | time / oracle | mode switches | slip events | effort |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for g, per_seed in groups.items():
        rates = np.array([[np.mean([e.success for e in eps])] for eps in per_seed])
        point, lo, hi = stratified_bootstrap_ci(rates)
        s = summarise([e for eps in per_seed for e in eps])
        ratio, norm = "–", "–"
        if oracle_eps is not None:
            r = [a.time / o.time for eps in per_seed for a, o in zip(eps, oracle_eps) if a.success and o.success]
            ratio = f"{np.mean(r):.2f}" if r else "–"
            if oracle_rate > random_rate:
                n_point, n_lo, n_hi = stratified_bootstrap_ci(oracle_normalised(rates, oracle_rate, random_rate))
                norm = f"{n_point:.2f} [{n_lo:.2f}, {n_hi:.2f}]"
        lines.append(f"| {g} | {len(per_seed)} | {100 * point:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | {norm} | "
                     f"{s['final_distance']:.3f} | {s['time_to_goal']:.1f} | {ratio} | {s['switches']:.1f} | "
                     f"{s['slip_events']:.2f} | {s['effort']:.3f} |")
    table = "\n".join(lines)
    if oracle_eps is not None:
        table += (f"\n\noracle-normalised: (success - random) / (oracle - random), per training seed, with "
                  f"{oracle_name} = {100 * oracle_rate:.0f} % and random = {100 * random_rate:.0f} %"
                  + ("" if "random" in groups else " (not evaluated here: taken as 0)") + ".")
    # success by travel direction: a learner that only learned one way shows here
    dirs = ["| policy | success, goal direction + | success, goal direction − |", "|---|---|---|"]
    for g, per_seed in groups.items():
        eps = [e for s_ in per_seed for e in s_]
        cell = []
        for sign in (1, -1):
            ok = [e.success for e in eps if e.goal_direction == sign]
            cell.append(f"{100 * np.mean(ok):.1f} % ({len(ok)} episodes)" if ok else "–")
        dirs.append(f"| {g} | {cell[0]} | {cell[1]} |")
    table += "\n\nBy goal direction (sign of the summed initial slider error):\n\n" + "\n".join(dirs)
    print(table)
    with open(os.path.join(args.out, "results.md"), "w") as fh:
        fh.write(f"{args.env}, {args.tasks} tasks (task set {args.task_set}), episode limit {limit}\n\n{table}\n")
    with open(os.path.join(args.out, "episodes.csv"), "w", newline="") as fh:
        rows = [e.row() for per_seed in groups.values() for eps in per_seed for e in eps]
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)

    # ------------------------------------------------------------------ plots
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    bins = np.linspace(0, max(e.goal_distance for ps in groups.values() for eps in ps for e in eps) + 1e-9, 6)
    for g, per_seed in groups.items():
        eps = [e for s_ in per_seed for e in s_]
        d = np.array([e.goal_distance for e in eps])
        ok = np.array([e.success for e in eps])
        idx = np.digitize(d, bins) - 1
        centers = 0.5 * (bins[1:] + bins[:-1])
        ax.plot(centers, [ok[idx == i].mean() if np.any(idx == i) else np.nan for i in range(len(centers))],
                marker="o", label=g)
    ax.set_xlabel("initial goal distance [m]"), ax.set_ylabel("success rate"), ax.legend()
    fig.tight_layout(), fig.savefig(os.path.join(args.out, "success_vs_goal_distance.png"), dpi=120)
    if oracle_eps is not None:
        fig, ax = plt.subplots(figsize=(6, 4))
        for g, per_seed in groups.items():
            r = [a.time / o.time for eps in per_seed for a, o in zip(eps, oracle_eps) if a.success and o.success]
            if r and g != oracle_name:
                ax.hist(r, bins=20, alpha=0.5, label=g)
        ax.set_xlabel(f"time-to-goal / {oracle_name}"), ax.legend()
        fig.tight_layout(), fig.savefig(os.path.join(args.out, "time_relative_to_oracle.png"), dpi=120)
    for g, dirs in runs.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        for d in dirs:
            f = os.path.join(d, "eval", "evaluations.npz")
            if os.path.exists(f):
                data = np.load(f)
                if "successes" in data and len(data["successes"]):
                    ax.plot(data["timesteps"], data["successes"].mean(axis=1), label=os.path.basename(d))
        ax.set_xlabel("timesteps"), ax.set_ylabel("eval success rate"), ax.legend()
        fig.tight_layout(), fig.savefig(os.path.join(args.out, f"learning_curves_{g.replace(':', '_')}.png"), dpi=120)
    if args.video:
        import imageio.v2 as imageio
        clips = [frames[g] for g in groups if frames.get(g)]
        n = max(len(c) for c in clips)
        side = [np.concatenate([c[min(i, len(c) - 1)] for c in clips], axis=1) for i in range(0, n, 2)]
        imageio.mimsave(os.path.join(args.out, "side_by_side.gif"), side, duration=0.2, loop=0)
    print(f"wrote {args.out}/results.md, episodes.csv and plots")


if __name__ == "__main__":
    main()
