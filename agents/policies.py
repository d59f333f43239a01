"""Saved agents: one format, one loader, and the policy specs of the evaluation.

A saved agent is a directory of data files; loading one runs no code from it
(nothing is unpickled)::

    agent.json          format and format_version (2), algo (one of ALGOS), env id,
                        env_kwargs (e.g. control), env_wrapper (the agent interface it
                        acts through: names of this project's wrappers only),
                        max_episode_steps, obs_clip (the clip of the normalised
                        observation: 10 as VecNormalize where absent, null for none),
                        policy (the network's architecture: space
                        shapes, net_arch, activation by name, ...), and provenance:
                        lm_envs version and git commit it was made with, training steps
    policy.safetensors  the network's weights (safetensors: tensors only)
    obs_rms.npz         the observation statistics it normalises its inputs with
                        (read with allow_pickle=False)

A training run directory of :func:`agents.train.train` holds the same three files
(written when the run ends) next to ``model.zip`` (the whole PPO, for ``--resume``) and
``vecnormalize.pkl``. Those two, and saved agents of format_version 1
(``policy.zip``), are SB3 pickles: :func:`load_policy` reads them only with
``trusted=True`` (and warns), since unpickling a file can run any code in it.
Everything is checked at load (fields, names, shapes against the env), with the
path and the field in the message. ``scripts/export_policy.py`` converts a run.

Policy specs (``scripts/evaluate.py --policies``): ``oracle:<method>`` (one of
``baselines.ORACLE_METHODS``), ``random``, and ``agent:<path or glob>`` for saved
agents and run directories (``ppo:`` and ``bc:`` are accepted too and check the
recorded algo). Each path a glob matches is one training seed of its group; the
group of a run directory (``runs/<env>/<tag>/seed<k>``) is its tag.
"""
from __future__ import annotations

import glob
import json
import math
import os
import pickle
import re
import subprocess
import warnings
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

FORMAT = "lm_envs-agent"
FORMAT_VERSION = 2
ALGOS = ("ppo", "bc", "sac", "td3", "iql", "td3_bc", "cql")
AGENT_FILE = "agent.json"
POLICY_FILE = "policy.safetensors"
LEGACY_POLICY_FILE = "policy.zip"     # format_version 1: an SB3 pickle (trusted=True only)
OBS_RMS_FILE = "obs_rms.npz"
SPEC_KINDS = ("oracle", "random", "agent", "ppo", "bc", "sac", "td3")
MAX_AGENT_JSON = 1 << 20              # [bytes] an agent.json is a few hundred bytes
OBS_CLIP = 10.0                       # the clip of normalised observations: VecNormalize's clip_obs default


class NormalisedPolicy:
    """An SB3 policy that normalises raw observations first, as VecNormalize did in
    training (what evaluation, the demo and DAgger need).

    Args:
        policy: an SB3 ``ActorCriticPolicy``.
        obs_rms: the observation statistics (``RunningMeanStd``) or None (no normalisation).
        clip: the observation clip of VecNormalize (None: no clip, as d3rlpy's scaler).
    """

    def __init__(self, policy: Any, obs_rms: Any, clip: float | None = OBS_CLIP):
        self.policy, self.obs_rms, self.clip = policy, obs_rms, clip

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = (obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8)
            if self.clip is not None:
                obs = np.clip(obs, -self.clip, self.clip)
        action, _ = self.policy.predict(obs.astype(np.float32), deterministic=deterministic)
        return action, state

    def reset(self) -> None:
        pass


@dataclass
class LoadedAgent(NormalisedPolicy):
    """A policy loaded by :func:`load_policy`, with what its ``agent.json`` records."""

    policy: Any = None
    obs_rms: Any = None
    clip: float | None = OBS_CLIP
    path: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def algo(self) -> str:
        return self.meta["algo"]

    @property
    def env_id(self) -> str:
        return self.meta["env"]

    @property
    def env_wrapper(self) -> list:
        return list(self.meta.get("env_wrapper") or [])

    @property
    def stochastic(self) -> bool:
        """Whether the policy samples its actions (PPO, SAC, the clones); a TD3 actor (TD3,
        the offline agents) has only its deterministic action, so no sampled rows."""
        return (self.meta.get("policy") or {}).get("class") != "TD3Actor"


def provenance() -> dict[str, Any]:
    """The lm_envs version and, inside a git checkout, the commit (None elsewhere)."""
    import lm_envs

    commit = None
    try:
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        out = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        commit = out.stdout.strip() or None if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"lm_envs_version": lm_envs.__version__, "commit": commit}


def write_agent_json(directory: str, algo: str, env_id: str, env_wrapper: list | None,
                     max_episode_steps: int | None = None, **extra: Any) -> dict:
    """Write ``<directory>/agent.json`` (format, algo, env, interface, provenance)."""
    if algo not in ALGOS:
        raise ValueError(f"algo={algo!r} is not valid; choose one of {list(ALGOS)}")
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "algo": algo, "env": env_id,
            "env_wrapper": list(env_wrapper or []), "max_episode_steps": max_episode_steps,
            "env_kwargs": dict(extra.pop("env_kwargs", None) or {}), **provenance(), **extra}
    os.makedirs(directory, exist_ok=True)
    with open(os.path.join(directory, AGENT_FILE), "w") as fh:
        json.dump(meta, fh, indent=1)
    return meta


def read_agent_json(directory: str) -> dict:
    """The ``agent.json`` of a saved agent or run directory, checked field by field
    (ValueError naming the file and the field)."""
    from agents.wrappers import wrapper_classes
    from agents.zoo import check_zoo_list

    path = os.path.join(directory, AGENT_FILE)
    if not os.path.isfile(path):
        raise ValueError(f"{directory!r} is not a saved agent or training run: it has no {AGENT_FILE}")
    if os.path.getsize(path) > MAX_AGENT_JSON:
        raise ValueError(f"{path} is {os.path.getsize(path)} bytes: not an agent.json (at most {MAX_AGENT_JSON})")
    try:
        with open(path, encoding="utf-8") as fh:
            meta = json.load(fh)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not valid JSON ({e})") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{path} must hold a JSON object, got a {type(meta).__name__}")
    version = meta.get("format_version", 0)
    if isinstance(version, bool) or not isinstance(version, int) or not 0 <= version <= FORMAT_VERSION:
        raise ValueError(f"{path}: format_version {version!r} is not one this lm_envs reads (0 .. {FORMAT_VERSION}; "
                         f"a newer one needs a newer lm_envs)")
    if version == 0:      # run directories written before the format had a version: PPO runs
        meta = dict(meta, format=FORMAT, format_version=0, algo=meta.get("algo", "ppo"))
    if meta.get("format") != FORMAT:
        raise ValueError(f"{path}: format {meta.get('format')!r} is not {FORMAT!r}")
    if meta.get("algo") not in ALGOS:
        raise ValueError(f"{path}: algo {meta.get('algo')!r} is not one of {list(ALGOS)}")
    env_id = meta.get("env")
    if not isinstance(env_id, str) or env_id.split(":")[-1] not in _lm_env_ids():
        raise ValueError(f"{path}: env {env_id!r} is not an lm_envs id; valid: {sorted(_lm_env_ids())}")
    check_zoo_list(meta.get("env_wrapper") or [], wrapper_classes(), f"{path}: env_wrapper")
    if not isinstance(meta.get("env_kwargs") or {}, dict):
        raise ValueError(f"{path}: env_kwargs must be a dict, got {meta.get('env_kwargs')!r}")
    steps = meta.get("max_episode_steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int) or steps < 1):
        raise ValueError(f"{path}: max_episode_steps must be null or an int >= 1, got {steps!r}")
    clip = meta.get("obs_clip", OBS_CLIP)
    if clip is not None and (isinstance(clip, bool) or not isinstance(clip, (int, float)) or not 0 < clip < math.inf):
        raise ValueError(f"{path}: obs_clip must be null (no clip) or a number > 0, got {clip!r}")
    return meta


def _lm_env_ids() -> set[str]:
    import lm_envs
    return set(lm_envs.ENV_IDS) | set(lm_envs.OBSTACLE_ENV_IDS)


def save_policy(directory: str, policy: Any, obs_rms: Any, algo: str, env_id: str, env_wrapper: list | None,
                max_episode_steps: int | None = None, **extra: Any) -> dict:
    """Save a policy as a saved agent (see the module docstring); returns its agent.json."""
    config = write_policy_files(directory, policy, obs_rms)
    return write_agent_json(directory, algo, env_id, env_wrapper, max_episode_steps, policy=config, **extra)


def write_policy_files(directory: str, policy: Any, obs_rms: Any) -> dict:
    """``policy.safetensors`` and ``obs_rms.npz`` of an SB3 ActorCriticPolicy; returns
    its architecture (agent.json's ``policy`` entry)."""
    from agents.netformat import policy_config, save_weights

    os.makedirs(directory, exist_ok=True)
    config = policy_config(policy)
    save_weights(policy, os.path.join(directory, POLICY_FILE))
    np.savez(os.path.join(directory, OBS_RMS_FILE), mean=np.asarray(obs_rms.mean, dtype=np.float64),
             var=np.asarray(obs_rms.var, dtype=np.float64), count=np.float64(obs_rms.count))
    return config


def load_obs_rms(directory: str, frozen: bool = False, shape: tuple | None = None) -> Any:
    """The observation statistics of a saved agent (``frozen``: they no longer update),
    checked: arrays of ``shape`` (if given), finite, variances >= 0."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    path = os.path.join(directory, OBS_RMS_FILE)
    if not os.path.isfile(path):
        raise ValueError(f"{directory!r} has no {OBS_RMS_FILE} (the observation statistics of the agent)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k], dtype=np.float64) for k in ("mean", "var", "count")}
    except (KeyError, ValueError, OSError) as e:
        raise ValueError(f"{path} must be an .npz of float arrays mean, var and count ({e})") from None
    mean, var, count = arrays["mean"], arrays["var"], arrays["count"]
    if mean.ndim != 1 or var.shape != mean.shape or count.shape != () or (shape is not None and mean.shape != shape):
        raise ValueError(f"{path}: mean {mean.shape} and var {var.shape} must be vectors of the policy's "
                         f"observation shape {shape}, count a number")
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0) and np.isfinite(count)):
        raise ValueError(f"{path}: mean, var and count must be finite, var >= 0")
    from agents.netformat import FrozenRunningMeanStd

    rms = (FrozenRunningMeanStd if frozen else RunningMeanStd)(shape=mean.shape)
    rms.mean, rms.var, rms.count = mean, var, float(count)
    return rms


def load_policy(path: str, trusted: bool = False) -> LoadedAgent:
    """Load a saved agent by name (:func:`agents.pretrained.names`), a saved agent
    directory or a training run directory, checked against its env.

    ``trusted=True`` also reads SB3 pickles (a run's ``model.zip`` and
    ``vecnormalize.pkl``, format_version 1's ``policy.zip``): only for files you made
    yourself, since unpickling runs whatever code a file holds."""
    from agents.pretrained import resolve

    path = resolve(path)
    if not os.path.isdir(path):
        raise ValueError(f"{path!r} is not a directory or a shipped agent's name: a saved agent is a directory with "
                         f"{AGENT_FILE}, {POLICY_FILE} and {OBS_RMS_FILE} (scripts/export_policy.py makes one from a "
                         f"run); shipped agents: {_shipped()}")
    meta = read_agent_json(path)
    if os.path.isfile(os.path.join(path, POLICY_FILE)):
        from agents.netformat import load_weights

        policy = load_weights(meta.get("policy"), os.path.join(path, POLICY_FILE), os.path.join(path, AGENT_FILE))
        rms = load_obs_rms(path, shape=tuple(policy.observation_space.shape))
    else:
        policy, rms = _load_pickled(path, trusted, meta["algo"])
    agent = LoadedAgent(policy=policy, obs_rms=rms, clip=meta.get("obs_clip", OBS_CLIP), path=path, meta=meta)
    _check_against_env(agent)
    return agent


def _shipped() -> list[str]:
    from agents.pretrained import names
    return names()


def _load_pickled(path: str, trusted: bool, algo: str = "ppo") -> tuple[Any, Any]:
    """An SB3-pickled policy and its statistics (``trusted`` only)."""
    legacy, run = os.path.join(path, LEGACY_POLICY_FILE), os.path.join(path, "model.zip")
    if not (os.path.isfile(legacy) or os.path.isfile(run)):
        raise ValueError(f"{path!r} has neither {POLICY_FILE} (saved agent) nor model.zip (training run)")
    if not trusted:
        raise ValueError(f"{path!r} holds its policy only as an SB3 pickle ({'policy.zip' if os.path.isfile(legacy) else 'model.zip'}"
                         f"), which can run code when loaded: pass trusted=True (evaluate.py --trusted) if you made it "
                         f"yourself, or convert it once with scripts/export_policy.py --trusted")
    warnings.warn(f"unpickling {path} (trusted=True): only load files you made yourself", stacklevel=3)
    if os.path.isfile(legacy):
        from stable_baselines3.common.policies import ActorCriticPolicy
        return ActorCriticPolicy.load(legacy, device="cpu"), load_obs_rms(path)
    import stable_baselines3

    model = getattr(stable_baselines3, "PPO" if algo in ("ppo", "bc") else algo.upper()).load(run, device="cpu")
    policy, rms = (model.policy if algo in ("ppo", "bc") else model.actor), None
    vn = os.path.join(path, "vecnormalize.pkl")
    if os.path.isfile(vn):
        with open(vn, "rb") as fh:
            rms = pickle.load(fh).obs_rms
    return policy, rms


def _check_against_env(agent: LoadedAgent) -> None:
    """The policy's observation and action shapes are those of its env seen through its
    env_wrapper (a policy of another env fails here, not at predict)."""
    env = make_agent_env(agent.env_id, agent)
    try:
        want_obs, want_act = env.observation_space.shape, env.action_space.shape
    finally:
        env.close()
    got_obs, got_act = agent.policy.observation_space.shape, agent.policy.action_space.shape
    where = os.path.join(agent.path, AGENT_FILE)
    if got_obs != want_obs or got_act != want_act:
        raise ValueError(f"{where}: the policy takes observations {got_obs} and gives actions {got_act}, but "
                         f"{agent.env_id} through its env_wrapper has {want_obs} and {want_act}")
    if agent.obs_rms is not None and tuple(np.shape(agent.obs_rms.mean)) != want_obs:
        raise ValueError(f"{where}: obs_rms has shape {np.shape(agent.obs_rms.mean)}, the env's observations {want_obs}")


def make_agent_env(env_id: str, agent: "LoadedAgent | str | None" = None, **make_kwargs: Any) -> gym.Env:
    """``gym.make(env_id, **env_kwargs, **make_kwargs)`` seen through the agent's
    env_wrapper: the env kwargs (e.g. ``control``) and the interface the agent was
    trained with (None: the raw env)."""
    from agents.config import wrapper_fn

    if isinstance(agent, str):
        from agents.pretrained import resolve
        agent = LoadedAgent(path=resolve(agent), meta=read_agent_json(resolve(agent)))
    env_kwargs = dict(agent.meta.get("env_kwargs") or {}) if agent is not None else {}
    env = gym.make(env_id, **{**env_kwargs, **make_kwargs})
    spec = agent.env_wrapper if agent is not None else []
    return wrapper_fn(spec)(env) if spec else env


@dataclass
class PolicyEntry:
    """One policy of a spec: ``group`` pools training seeds in the tables."""

    group: str
    name: str
    policy: Any
    agent: LoadedAgent | None = None
    env_kwargs: dict = field(default_factory=dict)    # what the policy's env needs (an oracle's control)


def policies_from_spec(spec: str, env_id: str, seed: int = 0, trusted: bool = False) -> list[PolicyEntry]:
    """The policies of one spec (see the module docstring); bad specs raise ValueError."""
    from baselines import ORACLE_METHODS, make_oracle, oracle_env_kwargs

    from agents.evaluation import RandomPolicy

    kind, _, arg = spec.partition(":")
    if kind not in SPEC_KINDS:
        raise ValueError(f"unknown policy spec {spec!r}; use oracle:<{'|'.join(ORACLE_METHODS)}>, random, "
                         f"agent:<path or glob> (ppo:/bc:/sac:/td3: check the algo)")
    if kind == "oracle":
        method = arg or "stroke"
        if method not in ORACLE_METHODS:
            raise ValueError(f"unknown oracle {method!r} in {spec!r}; valid: {list(ORACLE_METHODS)}")
        return [PolicyEntry(f"oracle:{method}", f"oracle:{method}", make_oracle(env_id, method), None,
                            oracle_env_kwargs(method))]
    if kind == "random":
        return [PolicyEntry("random", "random", RandomPolicy(gym.make(env_id).action_space, seed))]
    from agents.pretrained import resolve
    paths = sorted(p for p in glob.glob(resolve(arg)) if os.path.isfile(os.path.join(p, AGENT_FILE)))
    if not paths:
        raise ValueError(f"no saved agent or run directory (with {AGENT_FILE}) matches {arg!r} in {spec!r}")
    out = []
    for p in paths:
        agent = load_policy(p, trusted=trusted)
        if kind in ALGOS and agent.algo != kind:
            raise ValueError(f"{p} holds a {agent.algo} agent, not {kind}: use agent:{p}")
        if agent.env_id.split(":")[-1] != env_id.split(":")[-1]:
            raise ValueError(f"{p} was trained on {agent.env_id}, not {env_id}")
        norm = os.path.normpath(p)
        if os.path.isfile(os.path.join(p, "model.zip")) or re.fullmatch(r"seed\d+", os.path.basename(norm)):
            # a run (runs/<env>/<tag>/seed<k>; an offline run has no model.zip): the tag is the group
            group = os.path.basename(os.path.dirname(norm))
            name = f"{group}:{os.path.basename(norm)}"
        else:
            group = f"{agent.algo}:{os.path.dirname(norm) if len(paths) > 1 else norm}"
            name = f"{agent.algo}:{norm}"
        out.append(PolicyEntry(group, name, agent, agent))
    return out


def parse_policy_specs(specs: list[str], env_id: str, trusted: bool = False) -> list[PolicyEntry]:
    """Every spec's policies, all built (and so checked) before any evaluation runs."""
    return [entry for spec in specs for entry in policies_from_spec(spec, env_id, trusted=trusted)]
