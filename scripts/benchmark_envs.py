#!/usr/bin/env python
"""Env steps/s per robot and control mode, against the raw Pymunk cost of the
same scene measured in the same run. Prints a Markdown table.

    python scripts/benchmark_envs.py [--steps 3000]

ratio = (time of one env.step) / (substeps x time of one bare space.step): the
Python cost around the physics (controller, observation, info).
"""
from __future__ import annotations

import argparse
import time

import gymnasium as gym

import lm_envs


def bare_substep_cost(env: gym.Env, n: int) -> float:
    """Seconds per space.step of the env's own scene (no controller, no Python loop body)."""
    scene = env.unwrapped._scene
    step, dt = scene.space.step, env.unwrapped.params.dt
    t0 = time.perf_counter()
    for _ in range(n):
        step(dt)
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000, help="env steps per configuration")
    args = ap.parse_args()
    rows = []
    for env_id in lm_envs.ENV_IDS:
        for control in ("torque", "mode"):
            env = gym.make(env_id, control=control)
            env.action_space.seed(0)
            env.reset(seed=0)
            actions = [env.action_space.sample() for _ in range(args.steps)]
            t0 = time.perf_counter()
            for a in actions:
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset()
            per_step = (time.perf_counter() - t0) / args.steps
            env.reset(seed=0)
            sub = env.unwrapped.params.substeps
            raw = bare_substep_cost(env, args.steps * sub // 4)
            rows.append((env_id, control, 1.0 / per_step, per_step / (raw * sub), raw * 1e6))
            env.close()
    print("| env | control | env steps/s | bare space.step [us] | env step / (substeps x space.step) |")
    print("|---|---|---|---|---|")
    for env_id, control, sps, ratio, raw_us in rows:
        print(f"| {env_id} | {control} | {sps:,.0f} | {raw_us:.1f} | {ratio:.2f} |")
    print(f"\n{lm_envs.RobotParams().substeps} substeps per env step "
          f"({lm_envs.RobotParams().physics_hz} Hz physics, {lm_envs.RobotParams().control_hz} Hz control)")


if __name__ == "__main__":
    main()
