#!/usr/bin/env python
"""The main demo: the R3 oracle against the shipped learned agent, on the same tasks.

    python scripts/demo.py [--env LMRobot-R3-v0] [--agent agents/pretrained/LMRobot-R3-v0]
                           [--tasks 5] [--gif docs/r3_demo.gif]

Runs the stroke oracle, the shipped agent (PPO trained from scratch; how it was made
and how it scores: agents/pretrained/README.md) and a random policy on the same
seeded tasks (task set 0), prints the comparison and writes a side-by-side GIF
(oracle | agent) of task 0. Nothing is trained.
"""
from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym

import lm_envs  # noqa: F401
from agents.config import episode_limit
from agents.evaluation import RandomPolicy, run_episodes, summarise
from agents.policies import load_policy, make_agent_env
from agents.report import side_by_side_gif
from baselines import make_oracle

PRETRAINED = os.path.join(os.path.dirname(os.path.abspath(__import__("agents").__file__)), "pretrained")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R3-v0")
    ap.add_argument("--agent", default=None, help="a saved agent directory (default agents/pretrained/<env>)")
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--gif", default="docs/r3_demo.gif", help="'' for none")
    args = ap.parse_args()
    t0 = time.time()
    path = args.agent or os.path.join(PRETRAINED, args.env)
    if not os.path.isdir(path):
        ap.error(f"no saved agent at {path}; export one with scripts/export_policy.py or pass --agent")
    agent = load_policy(path)
    limit = episode_limit(args.env)
    print(f"{args.env}: {args.tasks} seeded tasks (task set 0), episode limit {limit} steps; "
          f"agent {path} ({agent.algo}, {agent.meta.get('timesteps', '?'):,} training steps)")
    render = "rgb_array" if args.gif else None
    policies = {"oracle:stroke": (make_oracle(args.env, "stroke"), None),
                f"agent ({agent.algo})": (agent, agent),
                "random": (RandomPolicy(gym.make(args.env).action_space, seed=0), None)}
    frames, rows = {}, []
    for name, (policy, who) in policies.items():
        fr: list = []
        eps = run_episodes(lambda: make_agent_env(args.env, who, max_episode_steps=limit, render_mode=render),
                           policy, name, args.tasks, frames=fr if args.gif else None)
        frames[name] = fr
        s = summarise(eps)
        rows.append(f"| {name} | {100 * s['success']:.0f} % | {s['final_distance']:.3f} | {s['time_to_goal']:.1f} | "
                    f"{s['switches']:.1f} | {s['slip_events']:.2f} |")
        print(f"  {name}: done", flush=True)
    print("\n| policy | success | final distance [m] | time-to-goal [s] | mode switches | slip events |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    if args.gif:
        side_by_side_gif([frames["oracle:stroke"], frames[f"agent ({agent.algo})"]], args.gif, stride=3, duration=0.3)
        print(f"\nwrote {args.gif} (left: oracle, right: agent; task 0)")
    print(f"total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
