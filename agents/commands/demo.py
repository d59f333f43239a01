#!/usr/bin/env python
"""The main demo: the yardstick oracles against the shipped learned agent, on the same tasks.

    lm-envs demo [--env LMRobot-R3-v0] [--agent LMRobot-R3-v0] [--tasks 5] [--gif r3_demo.gif]

Runs the dynamic oracle (time-optimal torque strokes, torque control: the fastest
policy of the project), the stroke oracle (the paper's kinematic plan, mode control)
and the shipped agent (how each was made and how it scores:
agents/pretrained/README.md) on the same seeded tasks (task set 0); on an obstacle
id the geometric oracle (the only one that plans around the circles) is the
reference instead. Prints success, collision-free episodes, time-to-goal and its
ratio to the reference's on the tasks both solve, and writes a side-by-side GIF of
task 0 with each panel labelled. Nothing is trained.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

import lm_envs  # noqa: F401
from agents import pretrained
from agents.config import episode_limit
from agents.evaluation import run_episodes, summarise
from agents.policies import load_policy, make_agent_env
from agents.report import label_frames, side_by_side_gif
from baselines import make_oracle, oracle_env_kwargs
from lm_envs.observation import has_obstacles


def _ratio(eps, ref) -> float:
    """Mean time-to-goal over the mean of the reference, on the tasks both solve."""
    ref_t = {e.seed: e.time for e in ref if e.success}
    both = [(e.time, ref_t[e.seed]) for e in eps if e.success and e.seed in ref_t]
    return float(np.mean([a for a, _ in both]) / np.mean([b for _, b in both])) if both else float("nan")


def _agent_kind(path: str) -> str:
    """"shipped agent" for a directory of agents/pretrained, "agent" for any other."""
    shipped = os.path.realpath(pretrained.HERE)
    return "shipped agent" if os.path.dirname(os.path.realpath(path)) == shipped else "agent"


def _references(env_id: str) -> dict:
    """The oracles the agent is shown against, the reference first: the dynamic and the
    stroke oracle; on an obstacle id the geometric oracle."""
    if has_obstacles(env_id):
        return {"geometric oracle (mode)": (make_oracle(env_id, "geometric"), None, {})}
    return {"dynamic oracle (torque)": (make_oracle(env_id, "dynamic"), None, oracle_env_kwargs("dynamic")),
            "stroke oracle (mode)": (make_oracle(env_id, "stroke"), None, {})}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R3-v0")
    ap.add_argument("--agent", default=None, help="a saved agent: a shipped agent's name (lm-envs agents) or a "
                    "directory (default: the shipped agent of --env)")
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--gif", default="r3_demo.gif", help="the side-by-side video of task 0 ('' for none)")
    args = ap.parse_args()
    t0 = time.time()
    try:
        agent = load_policy(args.agent or args.env)
    except ValueError as err:
        ap.error(f"{err}; pass --agent")
    limit = episode_limit(args.env)
    steps = agent.meta.get("timesteps")
    print(f"{args.env}: {args.tasks} seeded tasks (task set 0), episode limit {limit} steps; agent {agent.path} "
          f"({agent.algo}{f', {steps:,} training steps' if steps else ''})", flush=True)
    render = "rgb_array" if args.gif else None
    runs = _references(args.env)
    control = (agent.meta.get("env_kwargs") or {}).get("control", "mode")
    runs[f"{_agent_kind(agent.path)} ({agent.algo}, {control})"] = (agent, agent, {})
    frames, episodes = {}, {}
    for name, (policy, who, kwargs) in runs.items():
        fr: list = []
        episodes[name] = run_episodes(lambda: make_agent_env(args.env, who, max_episode_steps=limit,
                                                             render_mode=render, **kwargs),
                                      policy, name, args.tasks, frames=fr if args.gif else None, progress=True)
        frames[name] = fr
        print(f"  {name}: done", flush=True)
    reference = next(iter(runs))
    ref = episodes[reference]
    print(f"\n| policy | success | collision-free | time-to-goal [s] | time / {reference} | mode switches | "
          "slip events |")
    print("|---|---|---|---|---|---|---|")
    for name, eps in episodes.items():
        s = summarise(eps)
        print(f"| {name} | {100 * s['success']:.0f} % | {100 * s['collision_free']:.0f} % | "
              f"{s['time_to_goal']:.1f} | {_ratio(eps, ref):.2f} | {s['switches']:.1f} | {s['slip_events']:.2f} |")
    if args.gif:
        clips = [label_frames(frames[name], name) for name in runs]
        side_by_side_gif(clips, args.gif, stride=3, duration=0.3)
        print(f"\nwrote {args.gif} (task 0; left to right: {', '.join(runs)})")
    print(f"total {time.time() - t0:.0f} s")


if __name__ == "__main__":
    main()
