"""Evaluation on fixed seeded task sets, and the statistics to compare policies.

Every policy (oracle, random, PPO, BC) runs the same tasks: episode k of task seed
s is ``env.reset(seed=s * 100_000 + k)``. Metrics per episode: success,
final distance, time-to-goal (simulated s), mode switches, slip events (steps with
``info["slip_event"]``: more than ``lm_envs.SLIP_EVENT`` = 1 mm of foot slip), effort (mean normalised squared torque),
collisions (steps with ``info["collision"]`` on obstacle tasks), and the task's initial goal
distance and direction (sign of the summed slider error). Across training seeds:
the interquartile mean with a 95 % stratified bootstrap confidence interval
(Agarwal et al. 2021, as `rliable`; `tests/test_agents.py` checks that this numpy
version agrees with rliable), and the oracle-normalised score
(success - random) / (oracle - random) of :func:`oracle_normalised`.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass
from typing import Any, Callable, Iterable

import gymnasium as gym
import numpy as np

TASK_STRIDE = 100_000


@dataclass
class Episode:
    policy: str
    seed: int            # the reset seed of the task
    success: bool
    distance: float
    time: float
    steps: int
    switches: int
    slip_events: int
    effort: float
    goal_distance: float
    goal_direction: int  # sign of the summed initial slider error (goal - start): +1 or -1
    collisions: int = 0  # steps with a robot-obstacle contact (info["collision"], obstacle envs)

    def row(self) -> dict[str, Any]:
        return asdict(self)


def task_seed(task_set: int, k: int) -> int:
    return task_set * TASK_STRIDE + k


def saved_at(run_dir: str) -> float:
    """When a saved agent was last written: its model.zip (a training run) or its
    agent.json (agents without an SB3 model: clones, offline agents, exports)."""
    files = [os.path.join(run_dir, f) for f in ("model.zip", "agent.json")]
    return max((os.path.getmtime(f) for f in files if os.path.isfile(f)), default=0.0)


def cached_episodes(cache: str | None, key: Any, run: Callable[[], list[Episode]]) -> list[Episode]:
    """``run()``'s episodes, kept as JSON in the folder ``cache`` under a hash of ``key``
    (with lm_envs' version) and read back while ``key`` is unchanged; ``cache=None``
    always runs. A key names everything the episodes depend on: the env and its
    kwargs, the policy and when it was saved (:func:`saved_at`), the tasks, the
    episode limit, deterministic or sampled actions. Episodes depend on nothing else
    (sampled actions are seeded by the task), so a cached policy's rows equal a new
    run's; clear the folder after changing the env's code."""
    if not cache:
        return run()
    import lm_envs

    digest = hashlib.sha256(json.dumps([key, lm_envs.__version__], sort_keys=True, default=str).encode())
    path = os.path.join(cache, digest.hexdigest()[:20] + ".json")
    if os.path.isfile(path):
        with open(path) as fh:
            return [Episode(**e) for e in json.load(fh)]
    eps = run()
    os.makedirs(cache, exist_ok=True)
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "w") as fh:
        json.dump([e.row() for e in eps], fh)
    os.replace(tmp, path)                 # whole files only: concurrent evaluations share a cache
    return eps


def run_episodes(make_env: Callable[[], gym.Env], policy: Any, name: str, n_tasks: int | None = None,
                 task_set: int = 0, on_episode: Callable[[Episode], None] | None = None,
                 frames: list | None = None, seeds: Iterable[int] | None = None,
                 deterministic: bool = True, progress: bool = False) -> list[Episode]:
    """Run ``policy`` (anything with predict(obs) -> (action, state)) on tasks
    reset(seed=task_seed(task_set, k)) for k < n_tasks, or on explicit ``seeds``.
    ``frames`` collects the rendered frames of the first episode.
    ``deterministic=False`` samples the policy's actions (torch seeded with the task
    seed, so sampled episodes are reproducible too). ``progress``: a progress bar on a
    terminal (tqdm, where installed)."""
    env = make_env()
    seeds = list(seeds) if seeds is not None else [task_seed(task_set, k) for k in range(n_tasks or 0)]
    out = []
    for k, seed in enumerate(_progress(seeds, name) if progress else seeds):
        obs, info = env.reset(seed=seed)
        if not deterministic:
            import torch
            torch.manual_seed(seed)
        if hasattr(policy, "reset"):
            policy.reset()
        d0 = info["distance"]
        state = env.unwrapped.get_state()
        direction = 1 if sum(g - state[s] for s, g in state["goal"].items()) >= 0.0 else -1
        mode, switches, slips, effort, steps, hits = info["mode"], 0, 0, 0.0, 0, 0
        start = True
        if frames is not None and k == 0:
            frames.append(env.render())
        while True:
            action, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=deterministic)
            start = False
            obs, _, term, trunc, info = env.step(np.asarray(action, dtype=np.float32).reshape(env.action_space.shape))
            steps += 1
            switches += info["mode"] != mode
            mode = info["mode"]
            slips += bool(info["slip_event"])
            hits += bool(info.get("collision", False))
            effort += info["effort"]
            if frames is not None and k == 0:
                frames.append(env.render())
            if term or trunc:
                break
        ep = Episode(name, seed, bool(term), float(info["distance"]), steps * env.unwrapped.params.control_dt,
                     steps, switches, slips, effort / steps, float(d0), direction, hits)
        out.append(ep)
        if on_episode:
            on_episode(ep)
    env.close()
    return out


class RandomPolicy:
    def __init__(self, action_space: gym.spaces.Space, seed: int = 0):
        self.space = action_space
        self.space.seed(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return self.space.sample(), state


# ----------------------------------------------------------------- statistics
def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all entries (25 % trimmed each side, as rliable:
    scipy.stats.trim_mean(x, 0.25))."""
    x = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    n = len(x)
    cut = int(0.25 * n)
    return float(np.mean(x[cut:n - cut]))


def stratified_bootstrap_ci(scores: np.ndarray, statistic: Callable[[np.ndarray], float] = iqm,
                            reps: int = 2000, alpha: float = 0.05, seed: int = 0) -> tuple[float, float, float]:
    """Point estimate and (1 - alpha) percentile CI of ``statistic`` over a
    (runs x tasks) score matrix, resampling runs with replacement within each task
    (stratified bootstrap, Agarwal et al. 2021)."""
    s = np.asarray(scores, dtype=np.float64)
    if s.ndim == 1:
        s = s[:, None]
    n_runs, n_tasks = s.shape
    rng = np.random.default_rng(seed)
    stats = np.empty(reps)
    for b in range(reps):
        idx = rng.integers(0, n_runs, size=(n_runs, n_tasks))
        stats[b] = statistic(np.take_along_axis(s, idx, axis=0))
    lo, hi = np.percentile(stats, [100 * alpha / 2, 100 * (1 - alpha / 2)])
    return statistic(s), float(lo), float(hi)


def oracle_normalised(rates: np.ndarray, oracle: float, random: float = 0.0) -> np.ndarray:
    """Oracle-normalised scores (rate - random) / (oracle - random), as Atari's
    human-normalised score: 0 is the random policy, 1 the oracle, on the same tasks.
    ``rates``: success rates (any shape), ``oracle``/``random``: the reference rates."""
    oracle, random = float(oracle), float(random)
    if not (math.isfinite(oracle) and math.isfinite(random)) or oracle <= random:
        raise ValueError(f"oracle-normalised scores need an oracle rate above the random rate, "
                         f"got oracle={oracle}, random={random}")
    return (np.asarray(rates, dtype=np.float64) - random) / (oracle - random)


def _progress(seeds: list[int], name: str) -> Iterable[int]:
    try:
        from tqdm import tqdm
    except ImportError:
        return seeds
    return tqdm(seeds, desc=name, unit="task", leave=False, disable=None)


def summarise(episodes: Iterable[Episode]) -> dict[str, float]:
    eps = list(episodes)
    ok = [e for e in eps if e.success]
    return {
        "episodes": len(eps),
        "success": float(np.mean([e.success for e in eps])) if eps else float("nan"),
        "final_distance": float(np.mean([e.distance for e in eps])),
        "time_to_goal": float(np.mean([e.time for e in ok])) if ok else float("nan"),
        "switches": float(np.mean([e.switches for e in eps])),
        "slip_events": float(np.mean([e.slip_events for e in eps])),
        "effort": float(np.mean([e.effort for e in eps])),
        "collisions": float(np.mean([e.collisions for e in eps])),
        "collision_free": float(np.mean([e.collisions == 0 for e in eps])),
    }
