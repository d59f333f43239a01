"""Oracle demonstrations as Minari datasets (the ``demos`` extra).

The dataset id of an oracle is ``lm_envs/<robot>/oracle-<method>-v0`` (method one of
``baselines.ORACLE_METHODS``; the feedback oracle is the behaviour-cloning expert).
Episode k uses ``reset(seed=seed0 + k)``, apart from the evaluation task sets.
"""
from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np

from lm_envs.extras import require
from lm_envs.observation import robot_name

DEMO_SEED0 = 1_000_000      # task set 10: apart from the evaluation task sets


def default_dataset_id(env_id: str, method: str = "feedback") -> str:
    """``lm_envs/<robot>/oracle-<method>-v0``."""
    from baselines import ORACLE_METHODS

    if method not in ORACLE_METHODS:
        raise ValueError(f"method={method!r} is not valid; choose one of {list(ORACLE_METHODS)}")
    return f"lm_envs/{robot_name(env_id)}/oracle-{method}-v0"


def collect(env_id: str, method: str = "feedback", episodes: int = 200, seed0: int = DEMO_SEED0,
            dataset_id: str | None = None, max_episode_steps: int | None = None, overwrite: bool = True,
            log: Callable[[str], None] | None = print) -> Any:
    """Record ``episodes`` oracle episodes as a Minari dataset; returns the dataset.

    The oracle succeeds on every default task (README), so every episode is kept."""
    minari = require("minari", "demos", "recording demonstrations")
    from baselines import make_oracle

    dataset_id = dataset_id or default_dataset_id(env_id, method)
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if overwrite and dataset_id in minari.list_local_datasets():
        minari.delete_dataset(dataset_id)
    kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
    env = minari.DataCollector(gym.make(env_id, **kwargs), record_infos=False)
    policy = make_oracle(env_id, method)
    for k in range(episodes):
        obs, _ = env.reset(seed=seed0 + k)
        policy.reset()
        while True:
            action, _ = policy.predict(obs)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        if log and ((k + 1) % 25 == 0 or k + 1 == episodes):
            log(f"  {k + 1}/{episodes} episodes")
    dataset = env.create_dataset(
        dataset_id=dataset_id, algorithm_name=f"lm_envs {method} oracle (baselines.make_oracle)",
        author="lm_envs", author_email="lm_envs@example.org", code_permalink="https://example.org/lm_envs",
        description=f"{episodes} episodes of the {method} oracle on {env_id}, seeds {seed0}..{seed0 + episodes - 1}",
        eval_env=env_id)
    env.close()
    return dataset


def oracle_pairs(env_id: str, method: str = "feedback", episodes: int = 200, seed0: int = DEMO_SEED0,
                 max_episode_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(observation, action) pairs of ``episodes`` oracle episodes, in memory (the
    same episodes :func:`collect` records, without Minari)."""
    from baselines import make_oracle

    kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
    env = gym.make(env_id, **kwargs)
    policy = make_oracle(env, method)
    obs_all, act_all = [], []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed0 + k)
        policy.reset()
        while True:
            action, _ = policy.predict(obs)
            obs_all.append(obs)
            act_all.append(action)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
    env.close()
    return np.asarray(obs_all, dtype=np.float64), np.asarray(act_all, dtype=np.float32)


def load_pairs(dataset_id: str) -> tuple[np.ndarray, np.ndarray]:
    """All (observation, action) pairs of a Minari dataset (the final observation of
    each episode, which has no action, is dropped)."""
    minari = require("minari", "demos", "loading demonstrations")
    ds = minari.load_dataset(dataset_id)
    obs, act = [], []
    for ep in ds.iterate_episodes():
        obs.append(np.asarray(ep.observations)[:-1])
        act.append(np.asarray(ep.actions))
    return np.concatenate(obs), np.concatenate(act)
