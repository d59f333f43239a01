"""Hyperparameters (rl-zoo format, ``agents/hyperparams/ppo.yml``, shipped as package
data) and the env_wrapper / callback lists they name."""
from __future__ import annotations

import ast
import os
from typing import Any, Callable

import gymnasium as gym

# RL episode limits (a few times the stroke oracle's time-to-goal); passed to gym.make
RL_EPISODE_STEPS = {"R1": 400, "R2": 400, "R3": 800}
HYPERPARAMS_DIR = os.path.join(os.path.dirname(__file__), "hyperparams")
DEFAULT_HYPERPARAMS = os.path.join(HYPERPARAMS_DIR, "ppo.yml")
ALGORITHMS = ("ppo", "sac", "td3")     # the stable-baselines3 algorithms a run trains (agents.train)


def default_conf_file(algo: str) -> str:
    """The shipped rl-zoo hyperparameter file of ``algo`` (agents/hyperparams/<algo>.yml)."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo={algo!r} is not valid; choose one of {list(ALGORITHMS)}")
    return os.path.join(HYPERPARAMS_DIR, f"{algo}.yml")
ZOO_ONLY_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "callback", "noise_type", "noise_std")
NOISE_TYPES = ("normal",)      # rl-zoo's noise_type values this project reads (TD3's exploration)


CONTROLS = ("mode", "torque")
OBS_FORMATS = ("flat", "goal")


def hyperparams_key(env_id: str, control: str = "mode", obs_format: str = "flat") -> str:
    """The conf-file key of an env id: the id in mode control with flat observations
    (rl-zoo's key); ``"<control>/"`` before it in another control, ``"goal/"`` for the
    goal format (e.g. ``"goal/LMRobot-R1-v0"``, SAC + HER)."""
    if control not in CONTROLS:
        raise ValueError(f"control={control!r} is not valid; choose one of {list(CONTROLS)}")
    if obs_format not in OBS_FORMATS:
        raise ValueError(f"obs_format={obs_format!r} is not valid; choose one of {list(OBS_FORMATS)}")
    prefix = ("" if control == "mode" else f"{control}/") + ("goal/" if obs_format == "goal" else "")
    return prefix + env_id.split(":")[-1]


def replay_buffer_classes() -> dict[str, type]:
    """The replay buffers a conf file's ``replay_buffer_class`` may name (as rl-zoo
    writes it): SB3's HerReplayBuffer."""
    from stable_baselines3 import HerReplayBuffer
    return {"HerReplayBuffer": HerReplayBuffer}


def _replay_buffer(kwargs: dict, where: str) -> None:
    """Resolve ``replay_buffer_class`` of an algorithm's kwargs by name (allow-list)."""
    name = kwargs.get("replay_buffer_class")
    if name is None:
        return
    allowed = replay_buffer_classes()
    if name not in allowed:
        raise ValueError(f"{where}: replay_buffer_class {name!r} is not valid; choose one of {sorted(allowed)}")
    kwargs["replay_buffer_class"] = allowed[name]
    rb = kwargs.get("replay_buffer_kwargs", {})
    if not isinstance(rb, dict):
        raise ValueError(f"{where}: replay_buffer_kwargs must be a mapping, got {rb!r}")


def load_hyperparams(env_id: str, path: str = DEFAULT_HYPERPARAMS, control: str = "mode",
                     obs_format: str = "flat") -> dict[str, Any]:
    """The zoo entry for env_id (and control and obs_format, see :func:`hyperparams_key`):
    {'n_envs', 'n_timesteps', 'policy', 'normalize', 'env_wrapper', 'callback', 'kwargs':
    keyword arguments of the file's algorithm (stable_baselines3.PPO, SAC or TD3)}."""
    from lm_envs.extras import require

    yaml = require("yaml", "train", "reading hyperparameter files")
    with open(path) as fh:
        table = yaml.safe_load(fh)
    key = hyperparams_key(env_id, control, obs_format)
    if key not in table:
        raise ValueError(f"no hyperparameters for {key!r} in {path}; have {sorted(table)}")
    entry = dict(table[key])
    ppo = {k: v for k, v in entry.items() if k not in ZOO_ONLY_KEYS}
    if isinstance(ppo.get("policy_kwargs"), str):
        ppo["policy_kwargs"] = parse_policy_kwargs(ppo["policy_kwargs"], f"{path} [{key}] policy_kwargs")
    _replay_buffer(ppo, f"{path} [{key}]")
    noise = None
    if entry.get("noise_type") is not None:
        std = entry.get("noise_std", 0.1)
        if entry["noise_type"] not in NOISE_TYPES or isinstance(std, bool) or not isinstance(std, (int, float)) \
                or not 0 < std < 10:
            raise ValueError(f"{path} [{key}]: noise_type must be one of {list(NOISE_TYPES)} and noise_std a number "
                             f"in (0, 10), got {entry['noise_type']!r}, {std!r}")
        noise = (entry["noise_type"], float(std))
    return {"n_envs": int(entry.get("n_envs", 1)), "n_timesteps": int(float(entry.get("n_timesteps", 1e6))),
            "policy": entry.get("policy", "MlpPolicy"), "normalize": bool(entry.get("normalize", False)),
            "env_wrapper": entry.get("env_wrapper") or [], "callback": entry.get("callback") or [], "kwargs": ppo,
            "noise": noise}


# Activations a conf file may name in policy_kwargs (``nn.Tanh``), by their torch.nn names.
ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU")


def parse_policy_kwargs(text: str, where: str = "policy_kwargs") -> dict[str, Any]:
    """The zoo's ``policy_kwargs`` string (``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``)
    as a dict, read as data: ``dict(...)`` calls, lists, tuples, numbers, strings,
    booleans and ``nn.<activation>`` of :data:`ACTIVATIONS`; anything else (a call,
    a name, an attribute) raises ValueError naming it. Nothing is evaluated."""
    try:
        tree = ast.parse(text, mode="eval").body
    except SyntaxError as e:
        raise ValueError(f"{where}: {text!r} is not a Python literal ({e.msg})") from None
    return _literal(tree, where)


def _literal(node: ast.AST, where: str) -> Any:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float, str, bool, type(None))):
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) and isinstance(node.operand, ast.Constant) \
            and isinstance(node.operand.value, (int, float)) and not isinstance(node.operand.value, bool):
        return -node.operand.value
    if isinstance(node, (ast.List, ast.Tuple)):
        items = [_literal(x, where) for x in node.elts]
        return items if isinstance(node, ast.List) else tuple(items)
    if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
        return {_literal(k, where): _literal(v, where) for k, v in zip(node.keys, node.values)}
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args:
        return {kw.arg: _literal(kw.value, where) for kw in node.keywords if kw.arg is not None}
    if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in ("nn", "torch.nn") \
            and node.attr in ACTIVATIONS:
        import torch
        return getattr(torch.nn, node.attr)
    raise ValueError(f"{where}: {ast.unparse(node)!r} is not allowed; use dict(...), lists, numbers, strings and "
                     f"nn.<{'|'.join(ACTIVATIONS)}>")


def callback_classes() -> dict[str, type]:
    """The training callbacks a conf file's callback list may name."""
    from agents import callbacks as c
    return {f"agents.callbacks.{k.__name__}": k for k in (c.GoalCurriculum, c.EntropyDecay, c.CriticWarmup)}


def _classes(spec: list | str, allowed: dict[str, type], what: str) -> list[tuple[type, dict]]:
    from agents.zoo import check_zoo_list
    return [(allowed[name], kwargs) for name, kwargs in check_zoo_list(spec, allowed, what)]


def callbacks_from(spec: list | str) -> list:
    """The zoo's callback list, instantiated (names from :func:`callback_classes`)."""
    return [cls(**kwargs) for cls, kwargs in _classes(spec, callback_classes(), "callback")]


def wrapper_fn(spec: list) -> Callable[[gym.Env], gym.Env]:
    """:func:`agents.wrappers.wrapper_fn` (the env_wrapper list as one callable)."""
    from agents.wrappers import wrapper_fn as build
    return build(spec)


def episode_limit(env_id: str) -> int:
    """The RL episode limit of an env id (RL_EPISODE_STEPS)."""
    from lm_envs.observation import robot_name
    return RL_EPISODE_STEPS[robot_name(env_id)]
