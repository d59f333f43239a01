#!/usr/bin/env python
"""Trace one episode of an agent, step by step, next to the feedback oracle's label.

    python scripts/trace_episode.py --env LMRobot-R1-v0 --policy "ppo:runs/LMRobot-R1-v0/ppo_anchor/seed0" --task 45

Prints, every ``--every`` steps and at the end: the agent's action (mode scores, then
u, in the agent's interface), the env's mode, the slider errors, and the action the
feedback oracle (make_oracle(markov=True), the BC expert) would take in the same state,
mapped into the agent's interface. This is how the README's mean-action deadlocks
were read (tasks 45, 71, 53 of R1 seed 0). ``--policy`` takes one spec of
scripts/evaluate.py (ppo:<run dir> or bc:<policy.zip>); ``--sampled`` draws actions.
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

import lm_envs  # noqa: F401
import gymnasium as gym

from agents.config import agent_spec, episode_limit
from agents.evaluation import task_seed
from agents.wrappers import AgentInterface, obs_fields
from baselines import make_oracle

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from evaluate import build  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--policy", required=True, help="ppo:<run dir> or bc:<policy.zip> (one agent)")
    ap.add_argument("--task", type=int, default=0, help="task k of --task-set (reset seed as evaluate.py)")
    ap.add_argument("--task-set", type=int, default=0)
    ap.add_argument("--every", type=int, default=25, help="print every N steps")
    ap.add_argument("--sampled", action="store_true", help="sample the agent's actions (torch seeded by the task)")
    args = ap.parse_args()

    agents = build(args.policy, args.env)
    if len(agents) != 1 or agents[0][2] is None:
        raise SystemExit(f"--policy must name one trained agent (ppo:<run dir> or bc:<policy.zip>), got {args.policy!r}")
    name, policy, path = agents[0]
    # the raw env seen through the agent's wrappers as functions (as DAgger labels states)
    iface = AgentInterface(args.env, agent_spec(path).get("env_wrapper"))
    env = gym.make(args.env, max_episode_steps=episode_limit(args.env))
    base = env.unwrapped
    names = obs_fields(base.model.name)
    errors = [i for i, n in enumerate(names) if n.endswith("_error")]
    oracle = make_oracle(args.env, "stroke", markov=True)
    seed = task_seed(args.task_set, args.task)
    raw, info = env.reset(seed=seed)
    if args.sampled:
        import torch
        torch.manual_seed(seed)
    print(f"{name} on {args.env} task {args.task} (reset seed {seed}); action = mode scores "
          f"{[m.name for m in base.modes]} then u; oracle = the feedback oracle's label")
    t = 0
    while True:
        action, _ = policy.predict(iface.observation(raw), deterministic=not args.sampled)
        label = iface.agent_action(raw, oracle.predict(raw, deterministic=True)[0])
        shown = raw
        raw, reward, terminated, truncated, info = env.step(iface.env_action(raw, action))
        if t % args.every == 0 or terminated or truncated:
            err = " ".join(f"{names[i]}={shown[i]:+.3f}" for i in errors)
            print(f"t={t:4d} mode={info['mode'].name:12s} {err}  agent={np.round(action, 2)}  "
                  f"oracle={np.round(label, 2)}")
        t += 1
        if terminated or truncated:
            break
    print(f"end after {t} steps: success={info['is_success']}, distance={info['distance']:.3f} m")


if __name__ == "__main__":
    main()
