#!/usr/bin/env python
"""Record oracle episodes as a Minari dataset.

    python scripts/collect_demos.py --env LMRobot-R1-v0 --method stroke --episodes 200

    python scripts/collect_demos.py --env LMRobot-R3-v0 --markov --episodes 200

The dataset id is lm_envs/<robot>/oracle-v0, with --markov (the stroke oracle as a
state-feedback law, the expert of scripts/train_bc.py) lm_envs/<robot>/oracle-markov-v0,
or --dataset-id; Minari stores it
under $MINARI_DATASETS_PATH (default ~/.minari/datasets). Episode k uses
reset(seed=seed0 + k); only successful episodes are wanted, and the oracle
succeeds on every default task (README), so all are kept.
"""
from __future__ import annotations

import argparse

import gymnasium as gym
import minari

import lm_envs  # noqa: F401
from baselines import make_oracle
from lm_envs.observation import robot_name


def default_dataset_id(env_id: str, markov: bool = False) -> str:
    """lm_envs/<robot>/oracle-v0, or lm_envs/<robot>/oracle-markov-v0 for the feedback oracle."""
    return f"lm_envs/{robot_name(env_id)}/oracle{'-markov' if markov else ''}-v0"


def collect(env_id: str, method: str, episodes: int, seed0: int = 1_000_000, dataset_id: str | None = None,
            max_episode_steps: int | None = None, overwrite: bool = True,
            markov: bool = False) -> "minari.MinariDataset":
    dataset_id = dataset_id or default_dataset_id(env_id, markov)
    if overwrite and dataset_id in minari.list_local_datasets():
        minari.delete_dataset(dataset_id)
    kwargs = {"max_episode_steps": max_episode_steps} if max_episode_steps else {}
    env = minari.DataCollector(gym.make(env_id, **kwargs), record_infos=False)
    policy = make_oracle(env_id, method, markov=markov)
    name = f"{method} oracle{' (markov: state feedback)' if markov else ''}"
    for k in range(episodes):
        obs, _ = env.reset(seed=seed0 + k)
        policy.reset()
        while True:
            action, _ = policy.predict(obs)
            obs, _, term, trunc, _ = env.step(action)
            if term or trunc:
                break
        if (k + 1) % 25 == 0 or k + 1 == episodes:
            print(f"  {k + 1}/{episodes} episodes", flush=True)
    dataset = env.create_dataset(
        dataset_id=dataset_id, algorithm_name=f"lm_envs {name} (baselines.make_oracle)",
        author="lm_envs", author_email="lm_envs@example.org",
        code_permalink="https://example.org/lm_envs", description=(
            f"{episodes} episodes of the {name} on {env_id}, seeds {seed0}..{seed0 + episodes - 1}"),
        eval_env=env_id)
    env.close()
    return dataset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--method", default="stroke", choices=["stroke", "bracket"])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed0", type=int, default=1_000_000,
                    help="first task seed (default: task set 10, apart from the evaluation sets)")
    ap.add_argument("--markov", action="store_true",
                    help="record the stroke oracle as a state-feedback law (make_oracle(markov=True))")
    ap.add_argument("--dataset-id", default=None)
    args = ap.parse_args()
    ds = collect(args.env, args.method, args.episodes, args.seed0, args.dataset_id, markov=args.markov)
    print(f"dataset {ds.spec.dataset_id}: {ds.total_episodes} episodes, {ds.total_steps} steps")


if __name__ == "__main__":
    main()
