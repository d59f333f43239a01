"""Oracle demonstrations as Minari datasets (the ``demos`` extra).

The dataset id of an oracle is ``lm_envs/<robot>/<method>-expert-v0`` (method one of
``baselines.ORACLE_METHODS``; the feedback oracle is the behaviour-cloning expert): the
expert datasets of :mod:`agents.datasets`.
Episode k uses ``reset(seed=seed0 + k)``, apart from the evaluation task sets.
"""
from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np

from lm_envs.extras import require

DEMO_SEED0 = 1_000_000      # task set 10: apart from the evaluation task sets


def default_dataset_id(env_id: str, method: str = "feedback") -> str:
    """The expert dataset of an oracle: ``lm_envs/<robot>/<method>-expert-v0`` (agents.datasets)."""
    from agents.datasets import DatasetSpec

    return DatasetSpec(env_id, method, "expert").dataset_id


def collect(env_id: str, method: str = "feedback", episodes: int = 200, seed0: int = DEMO_SEED0,
            dataset_id: str | None = None, max_episode_steps: int | None = None, overwrite: bool = True,
            log: Callable[[str], None] | None = print) -> Any:
    """Record ``episodes`` oracle episodes as the Minari dataset ``dataset_id`` (default
    :func:`default_dataset_id`); returns the dataset (agents.datasets.record)."""
    from agents.datasets import DatasetSpec, record

    spec = DatasetSpec(env_id, method, "expert", episodes=episodes, max_episode_steps=max_episode_steps)
    return record(spec, overwrite, log, dataset_id=dataset_id or default_dataset_id(env_id, method), seed0=seed0)


def oracle_pairs(env_id: str, method: str = "feedback", episodes: int = 200, seed0: int = DEMO_SEED0,
                 max_episode_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(observation, action) pairs of ``episodes`` oracle episodes, in memory (the
    same episodes :func:`collect` records, without Minari)."""
    from baselines import make_oracle, oracle_env_kwargs

    kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
    env = gym.make(env_id, **kwargs, **oracle_env_kwargs(method))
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
