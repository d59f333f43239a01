#!/usr/bin/env python
"""The main demo: the R3 oracle against a shipped learned policy, on the same tasks.

    python scripts/demo.py [--env LMRobot-R3-v0] [--policy agents/pretrained/LMRobot-R3-v0/policy.zip]
                           [--tasks 5] [--gif docs/r3_demo.gif]

Runs the stroke oracle, the shipped agent (PPO trained from scratch, 97 % of the 100
default tasks; how it was made and how it scores: agents/pretrained/README.md)
and a random policy on the same seeded tasks (task set 0), prints the comparison
and writes a side-by-side GIF (oracle | agent) of task 0. Nothing is trained.
"""
from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401
from agents.bc import load_bc
from agents.config import episode_limit, make_agent_env
from agents.evaluation import RandomPolicy, run_episodes, summarise
from baselines import make_oracle

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R3-v0")
    ap.add_argument("--policy", default=None, help="default agents/pretrained/<env>/policy.zip")
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--gif", default="docs/r3_demo.gif", help="'' for none")
    args = ap.parse_args()
    t0 = time.time()
    path = args.policy or os.path.join(ROOT, "agents", "pretrained", args.env, "policy.zip")
    if not os.path.exists(path):
        raise SystemExit(f"no policy at {path}; ship one with scripts/export_policy.py or pass --policy")
    limit = episode_limit(args.env)
    print(f"{args.env}: {args.tasks} seeded tasks (task set 0), episode limit {limit} steps; agent {path}")

    def env_maker(agent_path=None):
        return lambda: make_agent_env(args.env, agent_path, max_episode_steps=limit,
                                      render_mode="rgb_array" if args.gif else None)

    policies = {"oracle:stroke": make_oracle(args.env, "stroke"),
                "agent (shipped)": load_bc(path),
                "random": RandomPolicy(gym.make(args.env).action_space, seed=0)}
    frames, rows = {}, []
    for name, policy in policies.items():
        fr: list = []
        agent_path = path if name == "agent (shipped)" else None     # the agent sees the env through its wrappers
        eps = run_episodes(env_maker(agent_path), policy, name, args.tasks, frames=fr if args.gif else None)
        frames[name] = fr
        s = summarise(eps)
        rows.append(f"| {name} | {100 * s['success']:.0f} % | {s['final_distance']:.3f} | {s['time_to_goal']:.1f} | "
                    f"{s['switches']:.1f} | {s['slip_events']:.2f} |")
        print(f"  {name}: done", flush=True)
    print("\n| policy | success | final distance [m] | time-to-goal [s] | mode switches | slip events |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    if args.gif:
        import imageio.v2 as imageio
        a, b = frames["oracle:stroke"], frames["agent (shipped)"]
        n = max(len(a), len(b))
        side = [np.concatenate([a[min(i, len(a) - 1)], b[min(i, len(b) - 1)]], axis=1) for i in range(0, n, 3)]
        os.makedirs(os.path.dirname(args.gif) or ".", exist_ok=True)
        imageio.mimsave(args.gif, side, duration=0.3, loop=0)
        print(f"\nwrote {args.gif} (left: oracle, right: agent; task 0)")
    print(f"total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
