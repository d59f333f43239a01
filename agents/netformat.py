"""The network part of the saved-agent format (:mod:`agents.policies`): an SB3
``ActorCriticPolicy`` (PPO) or the actor of SAC or TD3 as an architecture in plain
JSON and its weights in safetensors, and back. Loading builds the network from the JSON (every field
checked, classes named from allow-lists) and fills it with tensors only: no file
is unpickled, so no file can run code.
"""
from __future__ import annotations

import math
import os
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.sac.policies import Actor as SACActor
from stable_baselines3.td3.policies import Actor as TD3Actor

from agents.config import ACTIVATIONS

POLICY_CLASS = "ActorCriticPolicy"
ACTOR_CLASSES = {"SACActor": SACActor, "TD3Actor": TD3Actor}   # the off-policy actors, by their agent.json name
BOOL_FIELDS = ("squash_output", "full_std", "use_expln", "ortho_init", "share_features_extractor", "normalize_images")


class FrozenRunningMeanStd(RunningMeanStd):
    """Observation statistics that no longer update: a PPO run warm-started from a
    cloned policy keeps the inputs that policy was fitted on (VecNormalize would
    otherwise drift them and degrade the policy before PPO can adapt)."""

    def update(self, arr: np.ndarray) -> None:
        pass


def _box(space: gym.spaces.Box) -> dict[str, Any]:
    return {"shape": list(space.shape), "low": space.low.astype(np.float64).ravel().tolist(),
            "high": space.high.astype(np.float64).ravel().tolist()}


def policy_config(policy: Any) -> dict[str, Any]:
    """The architecture of ``policy`` as JSON data (agent.json's ``policy`` entry)."""
    if isinstance(policy, (SACActor, TD3Actor)):
        return _actor_config(policy)
    p = policy._get_constructor_parameters()
    if not isinstance(policy, ActorCriticPolicy) or p["use_sde"] or p["features_extractor_class"] is not FlattenExtractor:
        raise ValueError("the saved-agent format holds SB3 ActorCriticPolicy MLPs with a FlattenExtractor and no gSDE")
    if p["activation_fn"].__name__ not in ACTIVATIONS:
        raise ValueError(f"activation {p['activation_fn'].__name__} is not one of {list(ACTIVATIONS)}")
    return {"class": POLICY_CLASS, "observation_space": _box(p["observation_space"]),
            "action_space": _box(p["action_space"]), "net_arch": p["net_arch"],
            "activation_fn": p["activation_fn"].__name__, "log_std_init": float(p["log_std_init"]),
            **{k: bool(p[k]) if k in p else bool(getattr(policy, k)) for k in BOOL_FIELDS}}


def _actor_config(actor: Any) -> dict[str, Any]:
    p = actor._get_constructor_parameters()
    name = "SACActor" if isinstance(actor, SACActor) else "TD3Actor"
    if p.get("use_sde") or not isinstance(actor.features_extractor, FlattenExtractor):
        raise ValueError("the saved-agent format holds SAC / TD3 MLP actors with a FlattenExtractor and no gSDE")
    if p["activation_fn"].__name__ not in ACTIVATIONS:
        raise ValueError(f"activation {p['activation_fn'].__name__} is not one of {list(ACTIVATIONS)}")
    out = {"class": name, "observation_space": _box(p["observation_space"]), "action_space": _box(p["action_space"]),
           "net_arch": list(p["net_arch"]), "activation_fn": p["activation_fn"].__name__}
    if name == "SACActor":
        out["clip_mean"] = float(p["clip_mean"])
    return out


def flat_actor(actor: Any) -> tuple[Any, tuple[str, ...]]:
    """A SAC / TD3 actor on a Dict observation (``MultiInputPolicy``: a
    ``CombinedExtractor`` of flattened entries, no learned extractor) as the same
    actor on the entries concatenated in the extractor's key order
    (:class:`agents.wrappers.FlattenGoal`); returns it and the key order."""
    from stable_baselines3.common.torch_layers import CombinedExtractor

    ext = actor.features_extractor
    if not isinstance(ext, CombinedExtractor) or not all(isinstance(m, torch.nn.Flatten) for m in ext.extractors.values()):
        raise ValueError("flat_actor takes an actor whose CombinedExtractor only flattens each entry (MultiInputPolicy "
                         "on flat Box entries)")
    keys = tuple(ext.extractors)
    n = sum(int(np.prod(actor.observation_space[k].shape)) for k in keys)
    obs = gym.spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
    p = actor._get_constructor_parameters()
    extra = {"clip_mean": p["clip_mean"]} if isinstance(actor, SACActor) else {}
    flat = type(actor)(obs, p["action_space"], list(p["net_arch"]), FlattenExtractor(obs), n,
                       activation_fn=p["activation_fn"], normalize_images=False, **extra)
    flat.load_state_dict(actor.state_dict(), strict=True)
    flat.set_training_mode(False)
    return flat, keys


def flat_rms(obs_rms: dict, space: gym.spaces.Dict, keys: tuple[str, ...]) -> RunningMeanStd:
    """VecNormalize's per-key statistics as one RunningMeanStd of the concatenation
    (``keys`` order); an entry VecNormalize does not normalise keeps mean 0, var 1."""
    parts = []
    for k in keys:
        n = int(np.prod(space[k].shape))
        r = obs_rms.get(k)
        parts.append((np.zeros(n), np.ones(n) - 1e-8) if r is None else (np.ravel(r.mean), np.ravel(r.var)))
    out = RunningMeanStd(shape=(sum(len(m) for m, _ in parts),))
    out.mean, out.var = np.concatenate([m for m, _ in parts]), np.concatenate([v for _, v in parts])
    out.count = float(max([r.count for r in obs_rms.values()] or [1.0]))
    return out


def save_weights(policy: Any, path: str) -> None:
    """The policy's state dict as a safetensors file."""
    save_file({k: v.detach().cpu().contiguous() for k, v in policy.state_dict().items()}, path)


def _space(value: Any, where: str) -> gym.spaces.Box:
    if not isinstance(value, dict) or set(value) != {"shape", "low", "high"}:
        raise ValueError(f"{where} must be {{shape, low, high}}, got {value!r}"[:300])
    shape = value["shape"]
    if not (isinstance(shape, list) and len(shape) == 1 and isinstance(shape[0], int) and 1 <= shape[0] <= 4096):
        raise ValueError(f"{where}: shape must be [n] with 1 <= n <= 4096, got {shape!r}")
    try:
        low, high = (np.array(value[k], dtype=np.float64) for k in ("low", "high"))
    except (TypeError, ValueError):
        raise ValueError(f"{where}: low and high must be lists of numbers") from None
    if low.shape != tuple(shape) or high.shape != tuple(shape) or np.any(np.isnan(low)) or np.any(low > high):
        raise ValueError(f"{where}: low and high must be {shape[0]} numbers each with low <= high")
    return gym.spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def _net_arch(value: Any, where: str) -> Any:
    def sizes(v: Any) -> bool:
        return isinstance(v, list) and len(v) <= 16 and all(
            isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 4096 for n in v)
    if sizes(value) or (isinstance(value, dict) and set(value) <= {"pi", "vf"} and all(sizes(v) for v in value.values())):
        return value
    raise ValueError(f"{where}: net_arch must be a list of layer sizes or {{pi: [...], vf: [...]}}, got {value!r}")


def _build_actor(config: dict, where: str) -> Any:
    name = config.get("class")
    fields = {"class", "observation_space", "action_space", "net_arch", "activation_fn"}
    fields |= {"clip_mean"} if name == "SACActor" else set()
    if set(config) != fields:
        raise ValueError(f"{where}: a {name} 'policy' must have the fields {sorted(fields)}, got {sorted(config)}")
    if config["activation_fn"] not in ACTIVATIONS:
        raise ValueError(f"{where}: activation_fn {config['activation_fn']!r} is not one of {list(ACTIVATIONS)}")
    arch = config["net_arch"]
    if not isinstance(_net_arch(arch, where), list):
        raise ValueError(f"{where}: an actor's net_arch is a list of layer sizes, got {arch!r}")
    obs = _space(config["observation_space"], f"{where}: observation_space")
    extra = {}
    if name == "SACActor":
        c = config["clip_mean"]
        if isinstance(c, bool) or not isinstance(c, (int, float)) or not 0 < c < 100:
            raise ValueError(f"{where}: clip_mean must be a number in (0, 100), got {c!r}")
        extra["clip_mean"] = float(c)
    actor = ACTOR_CLASSES[name](obs, _space(config["action_space"], f"{where}: action_space"), arch,
                                FlattenExtractor(obs), int(obs.shape[0]),
                                activation_fn=getattr(torch.nn, config["activation_fn"]), normalize_images=False,
                                **extra)
    return actor


def build_policy(config: Any, where: str) -> Any:
    """An untrained ActorCriticPolicy, or SAC / TD3 actor, of a :func:`policy_config`
    (checked field by field)."""
    if isinstance(config, dict) and config.get("class") in ACTOR_CLASSES:
        return _build_actor(config, where)
    fields = {"class", "observation_space", "action_space", "net_arch", "activation_fn", "log_std_init", *BOOL_FIELDS}
    if not isinstance(config, dict) or set(config) != fields:
        got = sorted(config) if isinstance(config, dict) else type(config).__name__
        raise ValueError(f"{where}: 'policy' must have the fields {sorted(fields)}, got {got} (an agent saved before "
                         f"format_version 2 needs scripts/export_policy.py --trusted)")
    if config["class"] != POLICY_CLASS:
        raise ValueError(f"{where}: policy class {config['class']!r} is not one of "
                         f"{[POLICY_CLASS, *ACTOR_CLASSES]}")
    if config["activation_fn"] not in ACTIVATIONS:
        raise ValueError(f"{where}: activation_fn {config['activation_fn']!r} is not one of {list(ACTIVATIONS)}")
    std = config["log_std_init"]
    if isinstance(std, bool) or not isinstance(std, (int, float)) or not math.isfinite(std):
        raise ValueError(f"{where}: log_std_init must be a finite number, got {std!r}")
    for k in BOOL_FIELDS:
        if not isinstance(config[k], bool):
            raise ValueError(f"{where}: policy {k} must be true or false, got {config[k]!r}")
    return ActorCriticPolicy(_space(config["observation_space"], f"{where}: observation_space"),
                             _space(config["action_space"], f"{where}: action_space"), lambda _: 0.0,
                             net_arch=_net_arch(config["net_arch"], where),
                             activation_fn=getattr(torch.nn, config["activation_fn"]), log_std_init=float(std),
                             **{k: config[k] for k in BOOL_FIELDS})


def load_weights(config: Any, path: str, where: str) -> Any:
    """The policy of ``config`` with the weights of the safetensors file ``path``: every
    tensor the network has, of its shape, finite; nothing else."""
    policy = build_policy(config, where)
    if os.path.getsize(path) > 1 << 30:
        raise ValueError(f"{path} is over 1 GiB: not a policy of this format")
    try:
        weights = load_file(path, device="cpu")
    except (SafetensorError, OSError, ValueError) as e:
        raise ValueError(f"{path} is not a safetensors file ({e})") from None
    want = policy.state_dict()
    if set(weights) != set(want):
        raise ValueError(f"{path}: tensors {sorted(set(weights) ^ set(want))[:6]} differ from the network of {where}")
    for k, v in want.items():
        if weights[k].shape != v.shape or weights[k].dtype != v.dtype or not torch.isfinite(weights[k]).all():
            raise ValueError(f"{path}: tensor {k!r} must be finite {v.dtype} of shape {tuple(v.shape)}, got "
                             f"{weights[k].dtype} {tuple(weights[k].shape)}")
    policy.load_state_dict(weights, strict=True)
    policy.set_training_mode(False)
    return policy
