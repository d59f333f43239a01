#!/usr/bin/env python
"""The main demo: the R3 oracle against a policy learned from it, on the same tasks.

    python scripts/demo.py [--env LMRobot-R3-v0] [--demos 40] [--tasks 5] [--gif docs/r3_demo.gif]

1. records oracle demonstrations as a Minari dataset (seeds 1000.., not the test tasks);
2. behaviour-clones them into an SB3 ActorCriticPolicy (well under a minute on a CPU);
3. runs the stroke oracle, the cloned policy and a random policy on the same seeded
   tasks and prints the comparison; writes a side-by-side GIF (oracle | BC) of task 0.
Trained PPO agents: scripts/train_ppo.py and scripts/evaluate.py (README).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import gymnasium as gym
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
os.environ.setdefault("MINARI_DATASETS_PATH", os.path.abspath(os.path.join("runs", "demo", "minari")))

import lm_envs  # noqa: E402,F401
from agents.bc import NormalisedPolicy, behaviour_clone  # noqa: E402
from agents.config import episode_limit, load_hyperparams  # noqa: E402
from agents.evaluation import RandomPolicy, run_episodes, summarise  # noqa: E402
from baselines import make_oracle  # noqa: E402
from collect_demos import collect  # noqa: E402
from train_bc import load_pairs  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R3-v0")
    ap.add_argument("--demos", type=int, default=40)
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--gif", default="docs/r3_demo.gif")
    args = ap.parse_args()
    t0 = time.time()
    robot = args.env.split("-")[1]
    print(f"[1/3] recording {args.demos} oracle demonstrations ({os.environ['MINARI_DATASETS_PATH']})")
    collect(args.env, "stroke", args.demos, seed0=1000, dataset_id=f"lm_envs/{robot}/oracle-demo-v0")
    obs, act = load_pairs(f"lm_envs/{robot}/oracle-demo-v0")
    print(f"[2/3] behaviour cloning on {len(obs)} steps")
    env = gym.make(args.env)
    t_bc = time.time()
    res = behaviour_clone(obs, act, env.observation_space, env.action_space,
                          load_hyperparams(args.env)["ppo"].get("policy_kwargs"), epochs=args.epochs)
    print(f"      trained in {time.time() - t_bc:.0f} s")
    limit = episode_limit(args.env)
    print(f"[3/3] {args.tasks} seeded tasks, episode limit {limit} steps")

    def make_env():
        return gym.make(args.env, max_episode_steps=limit, render_mode="rgb_array" if args.gif else None)

    policies = {"oracle:stroke": make_oracle(args.env, "stroke"),
                "bc (from oracle demos)": NormalisedPolicy(res.policy, res.obs_rms),
                "random": RandomPolicy(env.action_space, seed=0)}
    frames, rows = {}, []
    for name, policy in policies.items():
        fr: list = []
        eps = run_episodes(make_env, policy, name, args.tasks, frames=fr if args.gif else None)
        frames[name] = fr
        s = summarise(eps)
        rows.append(f"| {name} | {100 * s['success']:.0f} % | {s['final_distance']:.3f} | {s['time_to_goal']:.1f} | "
                    f"{s['switches']:.1f} | {s['slip_events']:.2f} |")
    print("\n| policy | success | final distance [m] | time-to-goal [s] | mode switches | slip events |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))
    if args.gif:
        import imageio.v2 as imageio
        a, b = frames["oracle:stroke"], frames["bc (from oracle demos)"]
        n = max(len(a), len(b))
        side = [np.concatenate([a[min(i, len(a) - 1)], b[min(i, len(b) - 1)]], axis=1) for i in range(0, n, 3)]
        os.makedirs(os.path.dirname(args.gif) or ".", exist_ok=True)
        imageio.mimsave(args.gif, side, duration=0.3, loop=0)
        print(f"\nwrote {args.gif} (left: oracle, right: BC; task 0)")
    print(f"total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
