#!/usr/bin/env python
"""Trace one episode of an agent, step by step, next to the feedback oracle's label.

    python scripts/trace_episode.py --env LMRobot-R3-v0 --policy agent:agents/pretrained/LMRobot-R3-v0 --task 3

Prints, every ``--every`` steps and at the end: the agent's action (mode scores, then
u, in the agent's interface), the env's mode, the slider errors (obstacle ids: the
robot-obstacle clearance and collisions), and the action an oracle (``--oracle``,
default the feedback oracle, the BC expert; ``geometric`` on obstacle tasks) would take
in the same state, mapped into the agent's interface. This is how the README's mean-action deadlocks
were read (docs/experiments.md). ``--policy`` takes one spec of
scripts/evaluate.py (agent:<directory>); ``--sampled`` draws actions.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401
from agents.config import episode_limit
from agents.evaluation import task_seed
from agents.policies import parse_policy_specs
from agents.wrappers import AgentInterface, obs_fields
from baselines import make_oracle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--oracle", default="feedback", help="the oracle whose labels are shown (mode control: "
                    "feedback, stroke, bracket, geometric)")
    ap.add_argument("--policy", required=True, help="agent:<saved agent or run directory> (one agent)")
    ap.add_argument("--task", type=int, default=0, help="task k of --task-set (reset seed as evaluate.py)")
    ap.add_argument("--task-set", type=int, default=0)
    ap.add_argument("--every", type=int, default=25, help="print every N steps")
    ap.add_argument("--trusted", action="store_true", help="also read agents saved only as SB3 pickles")
    ap.add_argument("--sampled", action="store_true", help="sample the agent's actions (torch seeded by the task)")
    args = ap.parse_args()

    try:
        entries = parse_policy_specs([args.policy], args.env, trusted=args.trusted)
    except ValueError as err:
        ap.error(str(err))
    if len(entries) != 1 or entries[0].agent is None:
        ap.error(f"--policy must name one learned agent (agent:<directory>), got {args.policy!r}")
    name, policy = entries[0].name, entries[0].policy
    # the raw env seen through the agent's wrappers as functions (as DAgger labels states)
    iface = AgentInterface(args.env, entries[0].agent.env_wrapper)
    env = gym.make(args.env, max_episode_steps=episode_limit(args.env))
    base = env.unwrapped
    names = obs_fields(base.model.name, base.has_obstacles)
    errors = [i for i, n in enumerate(names) if n.endswith("_error")]
    oracle = make_oracle(args.env, args.oracle)
    seed = task_seed(args.task_set, args.task)
    raw, info = env.reset(seed=seed)
    if args.sampled:
        import torch
        torch.manual_seed(seed)
    print(f"{name} on {args.env} task {args.task} (reset seed {seed}); action = mode scores "
          f"{[m.name for m in base.modes]} then u; oracle = the {args.oracle} oracle's label")
    t = 0
    while True:
        action, _ = policy.predict(iface.observation(raw), deterministic=not args.sampled)
        label = iface.agent_action(raw, oracle.predict(raw, deterministic=True)[0])
        shown = raw
        raw, reward, terminated, truncated, info = env.step(iface.env_action(raw, action))
        if t % args.every == 0 or terminated or truncated:
            err = " ".join(f"{names[i]}={shown[i]:+.3f}" for i in errors)
            near = (f" clearance={info['obstacle_clearance']:.3f}{' COLLISION' if info['collision'] else ''}"
                    if "collision" in info else "")
            print(f"t={t:4d} mode={info['mode'].name:12s} {err}{near}  agent={np.round(action, 2)}  "
                  f"oracle={np.round(label, 2)}")
        t += 1
        if terminated or truncated:
            break
    print(f"end after {t} steps: success={info['is_success']}, distance={info['distance']:.3f} m")


if __name__ == "__main__":
    main()
