#!/usr/bin/env python
"""Env steps/s per robot and control mode, against the raw Pymunk cost of the
same scene measured in the same run. Prints Markdown tables: the single env, then
the batched env of ``gym.make_vec`` (steps/s per env and in total, N = 1, 8, 32, 128).

    python scripts/benchmark_envs.py [--steps 3000] [--batch-steps 20000] [--against DIR]

``--against DIR`` runs the same tables in a checkout of another version (e.g. a
``git worktree`` of an older commit) in the same run and prints both ratios side by
side. The first-step table times a new process from import to its first step, with
numba's cache warm and cold.

ratio = (time of one env step) / (substeps x time of one bare physics step): the
cost around the physics (controller, observation, info); 1.0 is physics alone. The
single env is compared with Pymunk's ``space.step`` called from Python, the batch
with Chipmunk's ``cpSpaceStep`` called from compiled code (the physics alone).
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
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


def bare_c_substep_cost(vec, n: int) -> float:
    """Seconds per cpSpaceStep of the batch's scenes called from compiled code (no Python at all)."""
    vec.reset(seed=0)
    vec.unwrapped.bare_physics(1)                                   # compile outside the timing
    vec.reset(seed=0)
    t0 = time.perf_counter()
    vec.unwrapped.bare_physics(n)
    return (time.perf_counter() - t0) / (n * vec.num_envs)


def batched_rows(env_id: str, control: str, sizes: tuple[int, ...], total: int, threads: int = 1) -> list[tuple]:
    """(N, env steps/s per env, total env steps/s, ratio to bare physics) of the batched env."""
    rows = []
    for n in sizes:
        vec = gym.make_vec(env_id, n, vectorization_mode="vector_entry_point", control=control, threads=threads)
        vec.action_space.seed(0)
        vec.reset(seed=0)
        vec.step(vec.action_space.sample())          # compile (or load) the kernel outside the timing
        steps = max(20, total // n)
        actions = [vec.action_space.sample() for _ in range(steps)]
        t0 = time.perf_counter()
        for a in actions:
            vec.step(a)
        per_env = (time.perf_counter() - t0) / (steps * n)
        vec.reset(seed=0)
        sub = vec.envs[0].params.substeps
        raw = bare_c_substep_cost(vec, max(100, total * sub // (4 * n)))
        rows.append((n, 1.0 / (per_env * n), 1.0 / per_env, per_env / (raw * sub)))
        vec.close()
    return rows


def ppo_steps_per_second(env_id: str, backend: str, timesteps: int, threads: int = 1) -> float:
    """SB3 PPO training throughput [env steps/s] with the id's ``ppo.yml`` settings
    (Pendulum-v1: the R1 entry's PPO settings on 8 DummyVecEnv envs with VecNormalize)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agents.config import load_hyperparams, wrapper_fn
    from agents.vec import make_train_env

    torch.set_num_threads(1)
    hp = load_hyperparams(env_id if env_id != "Pendulum-v1" else "LMRobot-R1-v0")
    n = hp["n_envs"]
    if env_id == "Pendulum-v1":
        env = VecNormalize(make_vec_env(env_id, n_envs=n, seed=0, vec_env_cls=DummyVecEnv))
    elif backend == "native":
        env = make_train_env(env_id, n, 0, hp, threads=threads)
    else:
        from agents.config import episode_limit
        env = VecNormalize(make_vec_env(env_id, n_envs=n, seed=0, vec_env_cls=DummyVecEnv,
                                        env_kwargs={"max_episode_steps": episode_limit(env_id)},
                                        wrapper_class=wrapper_fn(hp["env_wrapper"])))
    model = PPO(hp["policy"], env, seed=0, device="cpu", verbose=0, **hp["kwargs"])
    rollout = n * hp["kwargs"]["n_steps"]
    model.learn(rollout)                                   # warm-up: kernel, torch
    t0 = time.perf_counter()
    model.learn(max(rollout, timesteps // rollout * rollout), reset_num_timesteps=False)
    return (model.num_timesteps - rollout) / (time.perf_counter() - t0)


_FIRST_STEP = ("import time; t0 = time.perf_counter(); import gymnasium as gym, lm_envs; "
               "e = gym.make('LMRobot-R1-v0'); e.reset(seed=0); e.step(e.action_space.sample()); "
               "print(time.perf_counter() - t0)")


def first_step_seconds(root: str, cache_dir: str | None = None) -> float:
    """Seconds from a new process's start of import to its first env step (the code
    of ``root``); ``cache_dir``: numba's cache there (an empty one: a cold compile)."""
    env = dict(os.environ, PYTHONPATH=root, PYTHONWARNINGS="ignore")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    out = subprocess.run([sys.executable, "-c", _FIRST_STEP], env=env, cwd=root, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _key(cells: list[str]) -> tuple[str, ...]:
    """A row's leading cells: (env, control), (env, control, threads, N) or (env, backend, threads)."""
    return tuple(cells[:4] if len(cells) == 7 else cells[:3] if cells[1] in ("native", "dummy") else cells[:2])


def table_rows(markdown: str) -> dict[tuple[str, ...], str]:
    """The ratio column of this script's Markdown tables, keyed by :func:`_key`."""
    rows = {}
    for line in markdown.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) in (5, 7) and cells[0].startswith("LMRobot"):
            rows[_key(cells)] = cells[-1]
    return rows


def reference_tables(root: str, args: argparse.Namespace) -> tuple[str, dict]:
    """(commit, ratios) of this script's tables run in the checkout ``root``."""
    cmd = [sys.executable, os.path.join(root, "scripts", "benchmark_envs.py"), "--steps", str(args.steps),
           "--batch-steps", str(args.batch_steps), "--ppo-steps", str(args.ppo_steps), "--sizes", *map(str, args.sizes)]
    out = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=root, PYTHONWARNINGS="ignore"), cwd=root,
                         capture_output=True, text=True, check=True).stdout
    commit = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip() or root
    return commit, table_rows(out)


def with_reference(line: str, ref: dict | None, higher_is_faster: bool = False) -> str:
    """A table row with the reference version's figure (its last column) and this
    version's speed-up appended (a ratio to the physics: lower is faster; a throughput
    ratio: higher is)."""
    if ref is None:
        return line
    theirs = ref.get(_key([c.strip() for c in line.strip().strip("|").split("|")]))
    if theirs is None:
        return line + " - | - |"
    ours = float(re.sub(r"[^0-9.]", "", line.rsplit("|", 2)[-2]))
    speedup = ours / float(theirs) if higher_is_faster else float(theirs) / ours
    return line + f" {theirs} | {speedup:.2f} |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=3000, help="env steps per configuration")
    ap.add_argument("--batch-steps", type=int, default=20000, help="env steps (over all N envs) per batch size")
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 32, 128], help="batch sizes N")
    ap.add_argument("--ppo-steps", type=int, default=20480, help="PPO env steps per throughput row (0: skip)")
    ap.add_argument("--against", metavar="DIR", help="a checkout of another version to run side by side")
    args = ap.parse_args()
    ref_commit, ref = reference_tables(args.against, args) if args.against else (None, None)
    extra = f" ratio at {ref_commit} | speed-up |" if ref is not None else ""
    sep = "---|---|" if ref is not None else ""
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
    print("| env | control | env steps/s | bare space.step [us] | env step / (substeps x space.step) |" + extra)
    print("|---|---|---|---|---|" + sep)
    for env_id, control, sps, ratio, raw_us in rows:
        print(with_reference(f"| {env_id} | {control} | {sps:,.0f} | {raw_us:.1f} | {ratio:.2f} |", ref))
    print(f"\n{lm_envs.RobotParams().substeps} substeps per env step "
          f"({lm_envs.RobotParams().physics_hz} Hz physics, {lm_envs.RobotParams().control_hz} Hz control)")
    print("\nBatched env (gym.make_vec, vectorization_mode='vector_entry_point'):\n")
    print("| env | control | threads | N | env steps/s per env | total env steps/s | "
          "per-env step / (substeps x cpSpaceStep) |" + extra)
    print("|---|---|---|---|---|---|---|" + sep)
    for env_id in lm_envs.ENV_IDS:
        for control in ("torque", "mode"):
            for threads in (1, 2):
                for n, per_env, total, ratio in batched_rows(env_id, control, tuple(args.sizes), args.batch_steps,
                                                             threads):
                    print(with_reference(f"| {env_id} | {control} | {threads} | {n} | {per_env:,.0f} | {total:,.0f} | "
                                         f"{ratio:.2f} |", ref), flush=True)
    first_step_table(args.against, ref_commit)
    if args.ppo_steps:
        print("\nSB3 PPO training throughput (ppo.yml settings: 8 envs, n_steps 256, 10 epochs, 256x256 MLP; "
              "one process, one torch thread):\n")
        print("| env | env backend | env threads | PPO env steps/s | / Pendulum-v1 |" + extra.replace("ratio", "/ Pendulum-v1"))
        print("|---|---|---|---|---|" + sep)
        pend = ppo_steps_per_second("Pendulum-v1", "dummy", args.ppo_steps)
        print(f"| Pendulum-v1 | DummyVecEnv | 1 | {pend:,.0f} | 1.00 |", flush=True)
        for env_id in ("LMRobot-R1-v0", "LMRobot-R3-v0"):
            for backend, threads in (("native", 1), ("native", 2), ("dummy", 1)):
                sps = ppo_steps_per_second(env_id, backend, args.ppo_steps, threads)
                print(with_reference(f"| {env_id} | {backend} | {threads} | {sps:,.0f} | {sps / pend:.2f} |", ref, True),
                      flush=True)


def first_step_table(against: str | None, ref_commit: str | None) -> None:
    """A new process's import-to-first-step time, numba's cache warm and cold (best of 3 warm)."""
    here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    print("\nA new process, from import to its first step of LMRobot-R1-v0 [s]:\n")
    print("| version | warm cache (best of 3) | cold cache (compiles) |")
    print("|---|---|---|")
    for label, root in [("this", here)] + ([(ref_commit, against)] if against else []):
        first_step_seconds(root)                                     # fills the warm cache
        warm = min(first_step_seconds(root) for _ in range(3))
        with tempfile.TemporaryDirectory() as cold_dir:
            cold = first_step_seconds(root, cold_dir)
        print(f"| {label} | {warm:.2f} | {cold:.1f} |", flush=True)


if __name__ == "__main__":
    main()
