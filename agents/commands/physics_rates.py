#!/usr/bin/env python
"""The accuracy-cost curve of the physics rate and the solver iterations: for each
(physics_hz, iterations), the env's cost per step and what the oracles do on the
same seeded tasks. Prints a Markdown table.

    python scripts/physics_rates.py --env LMRobot-R1-v0 --tasks 50
    python scripts/physics_rates.py --env LMRobot-R3-v0 --rates 240 480 --iterations 20

Columns: env steps/s (random torque actions, this run); the stroke oracle (mode
control) and the dynamic oracle (torque control) on tasks reset(seed=0..tasks-1):
success, mean time-to-goal, slip events per episode and the share of episodes free of
slip events (a step with more than lm_envs.SLIP_EVENT = 1 mm of foot slip).
"""
from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401
from agents.evaluation import run_episodes
from baselines import make_oracle


def steps_per_second(env_id: str, params: dict, n: int) -> float:
    """Env steps/s of random torque actions (seeded)."""
    env = gym.make(env_id, control="torque", params=params, max_episode_steps=10**9)
    env.action_space.seed(0)
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(n)]
    t0 = time.perf_counter()
    for a in actions:
        env.step(a)
    return n / (time.perf_counter() - t0)


def oracle_cells(env_id: str, params: dict, method: str, tasks: int) -> str:
    """'success | time | slip events | slip-free' of an oracle on the seeded tasks."""
    control = "torque" if method == "dynamic" else "mode"
    make = lambda: gym.make(env_id, control=control, params=params)  # noqa: E731
    eps = run_episodes(make, make_oracle(make(), method), method, seeds=range(tasks))
    ok = [e for e in eps if e.success]
    time_cell = f"{np.mean([e.time for e in ok]):.2f}" if ok else "–"
    return (f"{100 * len(ok) / len(eps):.0f} % | {time_cell} | {np.mean([e.slip_events for e in eps]):.2f} | "
            f"{100 * np.mean([e.slip_events == 0 for e in eps]):.0f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--rates", type=int, nargs="+", default=[120, 240, 480], help="physics_hz values")
    ap.add_argument("--iterations", type=int, nargs="+", default=[10, 20], help="solver iterations")
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--steps", type=int, default=2000, help="env steps of the cost measurement")
    args = ap.parse_args()
    rows = ["| physics_hz | iterations | env steps/s | stroke: success | time [s] | slip events / ep | slip-free "
            "| dynamic: success | time [s] | slip events / ep | slip-free |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for hz in args.rates:
        for it in args.iterations:
            params = {"physics_hz": hz, "iterations": it}
            try:
                lm_envs.RobotParams.from_any(params)
            except ValueError as err:
                ap.error(f"physics_hz={hz}, iterations={it}: {err}")
            print(f"physics_hz={hz} iterations={it}", file=sys.stderr, flush=True)
            sps = steps_per_second(args.env, params, args.steps)
            rows.append(f"| {hz} | {it} | {sps:,.0f} | {oracle_cells(args.env, params, 'stroke', args.tasks)} | "
                        f"{oracle_cells(args.env, params, 'dynamic', args.tasks)} |")
    print(f"{args.env}, tasks reset(seed=0..{args.tasks - 1})\n")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
