"""Hyperparameters (rl-zoo format, ``agents/hyperparams/ppo.yml``, shipped as package
data) and the env_wrapper / callback lists they name."""
from __future__ import annotations

import importlib
import os
from typing import Any, Callable

import gymnasium as gym

# RL episode limits (a few times the stroke oracle's time-to-goal); passed to gym.make
RL_EPISODE_STEPS = {"R1": 400, "R2": 400, "R3": 800}
DEFAULT_HYPERPARAMS = os.path.join(os.path.dirname(__file__), "hyperparams", "ppo.yml")
ZOO_ONLY_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "callback")


CONTROLS = ("mode", "torque")


def hyperparams_key(env_id: str, control: str = "mode") -> str:
    """The conf-file key of an env id: the id in mode control (rl-zoo's key),
    ``"<control>/<id>"`` otherwise."""
    if control not in CONTROLS:
        raise ValueError(f"control={control!r} is not valid; choose one of {list(CONTROLS)}")
    key = env_id.split(":")[-1]
    return key if control == "mode" else f"{control}/{key}"


def load_hyperparams(env_id: str, path: str = DEFAULT_HYPERPARAMS, control: str = "mode") -> dict[str, Any]:
    """The zoo entry for env_id (and control, see :func:`hyperparams_key`): {'n_envs',
    'n_timesteps', 'policy', 'normalize', 'env_wrapper', 'callback', 'ppo': kwargs for
    stable_baselines3.PPO}."""
    from lm_envs.extras import require

    yaml = require("yaml", "train", "reading hyperparameter files")
    with open(path) as fh:
        table = yaml.safe_load(fh)
    key = hyperparams_key(env_id, control)
    if key not in table:
        raise ValueError(f"no hyperparameters for {key!r} in {path}; have {sorted(table)}")
    entry = dict(table[key])
    ppo = {k: v for k, v in entry.items() if k not in ZOO_ONLY_KEYS}
    if isinstance(ppo.get("policy_kwargs"), str):
        import torch
        ppo["policy_kwargs"] = eval(ppo["policy_kwargs"], {"dict": dict, "nn": torch.nn})  # zoo syntax
    return {"n_envs": int(entry.get("n_envs", 1)), "n_timesteps": int(float(entry.get("n_timesteps", 1e6))),
            "policy": entry.get("policy", "MlpPolicy"), "normalize": bool(entry.get("normalize", False)),
            "env_wrapper": entry.get("env_wrapper") or [], "callback": entry.get("callback") or [], "ppo": ppo}


def _classes(spec: list | str) -> list[tuple[type, dict]]:
    """[(class, kwargs)] of a zoo list ([{'module.Class': kwargs} or 'module.Class', ...])."""
    out = []
    for item in ([spec] if isinstance(spec, (str, dict)) else spec):
        (name, kwargs), = item.items() if isinstance(item, dict) else ((item, {}),)
        module, cls = name.rsplit(".", 1)
        out.append((getattr(importlib.import_module(module), cls), kwargs or {}))
    return out


def callbacks_from(spec: list | str) -> list:
    """The zoo's callback list, instantiated."""
    return [cls(**kwargs) for cls, kwargs in _classes(spec)]


def wrapper_fn(spec: list) -> Callable[[gym.Env], gym.Env]:
    """Build the zoo's env_wrapper list ([{'module.Class': kwargs}, ...]) as one callable."""
    wrappers = _classes(spec)

    def wrap(env: gym.Env) -> gym.Env:
        for cls, kwargs in wrappers:
            env = cls(env, **kwargs)
        return env
    return wrap


def episode_limit(env_id: str) -> int:
    """The RL episode limit of an env id (RL_EPISODE_STEPS)."""
    from lm_envs.observation import robot_name
    return RL_EPISODE_STEPS[robot_name(env_id)]
