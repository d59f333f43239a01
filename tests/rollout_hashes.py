"""Hashes of seeded rollouts of every id, control and observation format, with random
and oracle actions (tests/test_rollouts.py compares them with tests/data/rollout_hashes.json).

    python tests/rollout_hashes.py > tests/data/rollout_hashes.json     # re-record

Recorded: the obstacle-free ids at 44b8a54; the obstacle ids at the commit that gives
their scenes the spatial-hash broad phase (exact restores; their rollouts changed then).
"""
from __future__ import annotations

import hashlib
import json
import sys

import gymnasium as gym
import numpy as np

import lm_envs

STEPS = {"random": 1500, "oracle": 1500}


def _update(h, obs) -> None:
    if isinstance(obs, dict):
        for k in sorted(obs):
            h.update(np.asarray(obs[k]).tobytes())
    else:
        h.update(np.asarray(obs).tobytes())


def rollout_hash(env_id: str, control: str, obs_format: str, policy: str, steps: int) -> str:
    """sha256 of the observations and rewards of ``steps`` steps from reset(seed=1)
    (random actions: a seeded generator; resets unseeded after an episode ends)."""
    from baselines import make_oracle

    env = gym.make(env_id, control=control, obs_format=obs_format)
    h = hashlib.sha256()
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(7)
    oracle = make_oracle(env, "stroke" if control == "mode" else "dynamic") if policy == "oracle" else None
    for _ in range(steps):
        if oracle is None:
            a = rng.uniform(-1.0, 1.0, env.action_space.shape)
        else:
            a = oracle.predict(obs)[0]
        obs, r, term, trunc, _ = env.step(a)
        _update(h, obs)
        h.update(np.float64(r).tobytes())
        if term or trunc:
            obs, _ = env.reset()
            if oracle is not None:
                oracle.reset()
    return h.hexdigest()


def keys(ids=None):
    for env_id in ids or (lm_envs.ENV_IDS + lm_envs.OBSTACLE_ENV_IDS):
        for control in ("mode", "torque"):
            for obs_format in ("flat", "goal"):
                for policy in ("random", "oracle"):
                    yield env_id, control, obs_format, policy


if __name__ == "__main__":
    ids = sys.argv[1:] or None
    out = {"/".join(k): rollout_hash(*k, STEPS[k[3]]) for k in keys(ids)}
    print(json.dumps(out, indent=1))
