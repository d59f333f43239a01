#!/usr/bin/env python
"""Run an oracle policy (a planner of `baselines`) on seeded default tasks.

    python scripts/run_oracle.py --env LMRobot-R3-v0 --method stroke --episodes 20
    python scripts/run_oracle.py --env LMRobot-R1-v0 --method bracket --episodes 500 --workers 2 --quiet
    python scripts/run_oracle.py --env LMRobot-R3-v0 --episodes 1 --video docs/r3_oracle.gif

Episode k uses reset(seed=seed0 + k). Prints one line per episode and a Markdown
summary: success rate, time-to-goal (simulated s; mean and p95 over successes),
mode switches, slip events (info["slip_event"]: steps whose foot slip exceeds
lm_envs.SLIP_EVENT = 1 mm) and the share of episodes without any, robot-obstacle collisions (obstacle ids: steps with
info["collision"], and the share of episodes without any) and the median and p95
planning time per (re)plan.

    python scripts/run_oracle.py --env LMRobot-R1-Obstacles-v0 --method geometric --episodes 200 --workers 2
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
import time

import numpy as np

from baselines import ORACLE_METHODS
from lm_envs.params import RobotParams

def run_episode(env_id: str, method: str, seed: int, max_steps: int | None = None,
                frames: list | None = None, params: dict | None = None) -> dict:
    """One oracle episode on reset(seed=seed) (agents.evaluation.run_episodes);
    ``params``: RobotParams overrides of the env (the oracle uses the env's)."""
    import gymnasium as gym

    import lm_envs  # noqa: F401
    from agents.evaluation import run_episodes
    from baselines import make_oracle, oracle_env_kwargs

    kwargs = {"render_mode": "rgb_array"} if frames is not None else {}
    kwargs.update(oracle_env_kwargs(method))
    if params:
        kwargs["params"] = params
    if max_steps is not None:
        kwargs["max_episode_steps"] = max_steps
    policy = make_oracle(gym.make(env_id, **kwargs), method)
    ep, = run_episodes(lambda: gym.make(env_id, **kwargs), policy, method, seeds=[seed], frames=frames)
    out = {"seed": seed, "success": ep.success, "time": ep.time, "steps": ep.steps, "switches": ep.switches,
           "slip_events": ep.slip_events, "distance": ep.distance, "plan_times": policy.plan_times,
           "collisions": ep.collisions}
    for report in getattr(policy, "reports", [])[:1]:      # the dynamic oracle's planned breakdown
        if not hasattr(report, "stroke_time"):
            continue
        out.update(stroke_plan=report.stroke_time, swing_plan=report.swing_time, swings=report.swings,
                   strokes=report.strokes, loco_manip="LOCO_MANIP" in report.modes, refills=report.refills,
                   coast_steps=report.coast_steps)
    return out


def _worker(args: tuple) -> dict:
    return run_episode(*args)


def summarise(env_id: str, method: str, results: list[dict]) -> str:
    ok = [r for r in results if r["success"]]
    times = np.array([r["time"] for r in ok]) if ok else np.array([np.nan])
    plan = np.array([t for r in results for t in r["plan_times"]]) * 1e3
    hits = np.array([r.get("collisions", 0) for r in results])
    slips = np.array([r["slip_events"] for r in results])
    rows = [
        "| env | method | episodes | success | time-to-goal mean [s] | p95 [s] | mode switches | slip events / ep | "
        "slip-free episodes | collision steps / ep | collision-free episodes | median plan [ms] | p95 plan [ms] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        f"| {env_id} | {method} | {len(results)} | {100.0 * len(ok) / len(results):.1f} % | "
        f"{np.mean(times):.1f} | {np.percentile(times, 95):.1f} | "
        f"{np.mean([r['switches'] for r in results]):.1f} | "
        f"{np.mean(slips):.2f} | {100.0 * np.mean(slips == 0):.1f} % | {np.mean(hits):.2f} | {100.0 * np.mean(hits == 0):.1f} % | "
        f"{f'{np.median(plan):.3f}' if len(plan) else '–'} | {f'{np.percentile(plan, 95):.1f}' if len(plan) else '–'} |",
    ]
    if ok and "stroke_plan" in ok[0]:
        strokes = np.mean([r["stroke_plan"] for r in ok])
        swings = np.mean([r["swing_plan"] for r in ok])
        ratio = np.mean([r["time"] / (r["stroke_plan"] + r["swing_plan"]) for r in ok])
        rows += ["", "| planned strokes (brake-ended or rest_to_rest) [s] | planned swings, lift-off and touch-down [s] | "
                 "time / planned | strokes / ep | swings / ep | refill steps / ep | coasting steps / ep | "
                 "episodes using LOCO_MANIP |",
                 "|---|---|---|---|---|---|---|---|",
                 f"| {strokes:.2f} | {swings:.2f} | {ratio:.3f} | {np.mean([r['strokes'] for r in ok]):.2f} | "
                 f"{np.mean([r['swings'] for r in ok]):.2f} | {np.mean([r['refills'] for r in ok]):.1f} | "
                 f"{np.mean([r['coast_steps'] for r in ok]):.1f} | {100.0 * np.mean([r['loco_manip'] for r in ok]):.0f} % |"]
    return "\n".join(rows)


def save_video(frames: list, path: str, fps: int) -> None:
    import imageio.v2 as imageio

    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    if path.endswith(".gif"):
        imageio.mimsave(path, frames[::2], duration=2.0 / fps, loop=0)
    else:
        imageio.mimsave(path, frames, fps=fps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R3-v0")
    ap.add_argument("--method", default="stroke", choices=list(ORACLE_METHODS))
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--seed0", type=int, default=0, help="episode k uses seed seed0 + k")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--max-steps", type=int, default=None, help="override max_episode_steps")
    ap.add_argument("--video", default=None, help="save episode seed0 as .gif or .mp4")
    ap.add_argument("--render", action="store_true", help="show episode seed0 in a window")
    ap.add_argument("--quiet", action="store_true", help="no per-episode lines")
    ap.add_argument("--params", default=None, metavar="JSON",
                    help='RobotParams overrides of the env, e.g. \'{"physics_hz": 480}\'')
    args = ap.parse_args()
    params = None
    if args.params:
        try:
            params = json.loads(args.params)
            RobotParams.from_any(params)
        except ValueError as err:          # bad JSON or an unknown / invalid field
            ap.error(f"--params: {err}")

    t0 = time.perf_counter()
    if args.video or args.render:
        frames: list = []
        first = run_episode(args.env, args.method, args.seed0, args.max_steps, frames, params)
        if args.video:
            save_video(frames, args.video, fps=10)
            print(f"saved {len(frames)} frames to {args.video}")
        if args.render:
            import gymnasium as gym
            import lm_envs  # noqa: F401
            from baselines import make_oracle, oracle_env_kwargs
            env = gym.make(args.env, render_mode="human", **oracle_env_kwargs(args.method),
                           **({"params": params} if params else {}))
            pol = make_oracle(env, args.method)
            obs, _ = env.reset(seed=args.seed0)
            done = False
            while not done:
                obs, _, term, trunc, _ = env.step(pol.predict(obs)[0])
                done = term or trunc
            env.close()
        seeds = range(args.seed0 + 1, args.seed0 + args.episodes)
        results = [first]
    else:
        seeds = range(args.seed0, args.seed0 + args.episodes)
        results = []
    jobs = [(args.env, args.method, s, args.max_steps, None, params) for s in seeds]
    if args.workers > 1:
        with mp.get_context("spawn").Pool(args.workers) as pool:
            iterator = pool.imap(_worker, jobs)
            for r in iterator:
                results.append(r)
                _line(r, args.quiet, len(results), args.episodes)
    else:
        for job in jobs:
            results.append(_worker(job))
            _line(results[-1], args.quiet, len(results), args.episodes)
    print(summarise(args.env, args.method, results))
    print(f"(wall time {time.perf_counter() - t0:.0f} s)")


def _line(r: dict, quiet: bool, done: int, total: int) -> None:
    if not quiet:
        print(f"seed {r['seed']:4d}  {'ok  ' if r['success'] else 'FAIL'}  t={r['time']:6.1f} s  "
              f"switches={r['switches']:3d}  slip_events={r['slip_events']}  final distance={r['distance']:.4f} m")
    elif done % 50 == 0 or done == total:
        print(f"  {done}/{total} episodes", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
