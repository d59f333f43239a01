"""Saved agents: one format, one loader, and the policy specs of the evaluation.

A saved agent is a directory::

    agent.json      format and format_version, algo ("ppo", "bc"), env id, env_kwargs
                    (e.g. control), env_wrapper (the agent interface it acts through),
                    max_episode_steps, and
                    provenance: lm_envs version and git commit it was made with,
                    training timesteps
    policy.zip      the SB3 ActorCriticPolicy (no optimiser state)
    obs_rms.npz     the observation statistics it normalises its inputs with

A training run directory of :func:`agents.train.train` has the same ``agent.json``
next to ``model.zip`` (the whole PPO, for ``--resume``) and ``vecnormalize.pkl``.
:func:`load_policy` reads both; ``scripts/export_policy.py`` turns a run into a
saved agent.

Policy specs (``scripts/evaluate.py --policies``): ``oracle:<method>`` (one of
``baselines.ORACLE_METHODS``), ``random``, and ``agent:<path or glob>`` for saved
agents and run directories (``ppo:`` and ``bc:`` are accepted too and check the
recorded algo). Each path a glob matches is one training seed of its group.
"""
from __future__ import annotations

import glob
import json
import os
import pickle
import subprocess
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

FORMAT = "lm_envs-agent"
FORMAT_VERSION = 1
ALGOS = ("ppo", "bc")
AGENT_FILE = "agent.json"
POLICY_FILE = "policy.zip"
OBS_RMS_FILE = "obs_rms.npz"
SPEC_KINDS = ("oracle", "random", "agent", "ppo", "bc")


class NormalisedPolicy:
    """An SB3 policy that normalises raw observations first, as VecNormalize did in
    training (what evaluation, the demo and DAgger need).

    Args:
        policy: an SB3 ``ActorCriticPolicy``.
        obs_rms: the observation statistics (``RunningMeanStd``) or None (no normalisation).
        clip: the observation clip of VecNormalize.
    """

    def __init__(self, policy: Any, obs_rms: Any, clip: float = 10.0):
        self.policy, self.obs_rms, self.clip = policy, obs_rms, clip

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8), -self.clip, self.clip)
        action, _ = self.policy.predict(obs.astype(np.float32), deterministic=deterministic)
        return action, state

    def reset(self) -> None:
        pass


@dataclass
class LoadedAgent(NormalisedPolicy):
    """A policy loaded by :func:`load_policy`, with what its ``agent.json`` records."""

    policy: Any = None
    obs_rms: Any = None
    clip: float = 10.0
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
    """The ``agent.json`` of a saved agent or run directory, checked."""
    path = os.path.join(directory, AGENT_FILE)
    if not os.path.isfile(path):
        raise ValueError(f"{directory!r} is not a saved agent or training run: it has no {AGENT_FILE}")
    with open(path) as fh:
        meta = json.load(fh)
    version = meta.get("format_version", 0)
    if version > FORMAT_VERSION:
        raise ValueError(f"{path} has format_version {version}; this lm_envs reads up to {FORMAT_VERSION}: "
                         f"upgrade lm_envs")
    if version == 0:      # run directories written before the format had a version: PPO runs
        meta = dict(meta, format=FORMAT, format_version=0, algo=meta.get("algo", "ppo"))
    for key in ("algo", "env"):
        if key not in meta:
            raise ValueError(f"{path} lacks {key!r}")
    return meta


def save_policy(directory: str, policy: Any, obs_rms: Any, algo: str, env_id: str, env_wrapper: list | None,
                max_episode_steps: int | None = None, **extra: Any) -> dict:
    """Save a policy as a saved agent (see the module docstring); returns its agent.json."""
    os.makedirs(directory, exist_ok=True)
    policy.save(os.path.join(directory, POLICY_FILE))
    np.savez(os.path.join(directory, OBS_RMS_FILE), mean=obs_rms.mean, var=obs_rms.var, count=obs_rms.count)
    return write_agent_json(directory, algo, env_id, env_wrapper, max_episode_steps, **extra)


def load_obs_rms(directory: str, frozen: bool = False) -> Any:
    """The observation statistics of a saved agent (``frozen``: they no longer update)."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    from agents.bc import FrozenRunningMeanStd

    data = np.load(os.path.join(directory, OBS_RMS_FILE))
    rms = (FrozenRunningMeanStd if frozen else RunningMeanStd)(shape=data["mean"].shape)
    rms.mean, rms.var, rms.count = data["mean"], data["var"], float(data["count"])
    return rms


def load_policy(path: str) -> LoadedAgent:
    """Load a saved agent directory or a training run directory (``model.zip``)."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    if not os.path.isdir(path):
        raise ValueError(f"{path!r} is not a directory: a saved agent is a directory with {AGENT_FILE}, "
                         f"{POLICY_FILE} and {OBS_RMS_FILE} (scripts/export_policy.py makes one from a run)")
    meta = read_agent_json(path)
    if os.path.isfile(os.path.join(path, POLICY_FILE)):
        policy, rms = ActorCriticPolicy.load(os.path.join(path, POLICY_FILE), device="cpu"), load_obs_rms(path)
    elif os.path.isfile(os.path.join(path, "model.zip")):
        from stable_baselines3 import PPO

        policy, rms = PPO.load(os.path.join(path, "model.zip"), device="cpu").policy, None
        vn = os.path.join(path, "vecnormalize.pkl")
        if os.path.isfile(vn):
            with open(vn, "rb") as fh:
                rms = pickle.load(fh).obs_rms
    else:
        raise ValueError(f"{path!r} has neither {POLICY_FILE} (saved agent) nor model.zip (training run)")
    return LoadedAgent(policy=policy, obs_rms=rms, path=path, meta=meta)


def make_agent_env(env_id: str, agent: "LoadedAgent | str | None" = None, **make_kwargs: Any) -> gym.Env:
    """``gym.make(env_id, **env_kwargs, **make_kwargs)`` seen through the agent's
    env_wrapper: the env kwargs (e.g. ``control``) and the interface the agent was
    trained with (None: the raw env)."""
    from agents.config import wrapper_fn

    if isinstance(agent, str):
        agent = LoadedAgent(path=agent, meta=read_agent_json(agent))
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


def policies_from_spec(spec: str, env_id: str, seed: int = 0) -> list[PolicyEntry]:
    """The policies of one spec (see the module docstring); bad specs raise ValueError."""
    from baselines import ORACLE_METHODS, make_oracle, oracle_env_kwargs

    from agents.evaluation import RandomPolicy

    kind, _, arg = spec.partition(":")
    if kind not in SPEC_KINDS:
        raise ValueError(f"unknown policy spec {spec!r}; use oracle:<{'|'.join(ORACLE_METHODS)}>, random, "
                         f"agent:<path or glob> (ppo:/bc: check the algo)")
    if kind == "oracle":
        method = arg or "stroke"
        if method not in ORACLE_METHODS:
            raise ValueError(f"unknown oracle {method!r} in {spec!r}; valid: {list(ORACLE_METHODS)}")
        return [PolicyEntry(f"oracle:{method}", f"oracle:{method}", make_oracle(env_id, method), None,
                            oracle_env_kwargs(method))]
    if kind == "random":
        return [PolicyEntry("random", "random", RandomPolicy(gym.make(env_id).action_space, seed))]
    paths = sorted(p for p in glob.glob(arg) if os.path.isfile(os.path.join(p, AGENT_FILE)))
    if not paths:
        raise ValueError(f"no saved agent or run directory (with {AGENT_FILE}) matches {arg!r} in {spec!r}")
    out = []
    for p in paths:
        agent = load_policy(p)
        if kind in ALGOS and agent.algo != kind:
            raise ValueError(f"{p} holds a {agent.algo} agent, not {kind}: use agent:{p}")
        if agent.env_id.split(":")[-1] != env_id.split(":")[-1]:
            raise ValueError(f"{p} was trained on {agent.env_id}, not {env_id}")
        norm = os.path.normpath(p)
        if os.path.isfile(os.path.join(p, "model.zip")):         # a run: runs/<env>/<tag>/seed<k>
            group = os.path.basename(os.path.dirname(norm))
            name = f"{group}:{os.path.basename(norm)}"
        else:
            group = f"{agent.algo}:{os.path.dirname(norm) if len(paths) > 1 else norm}"
            name = f"{agent.algo}:{norm}"
        out.append(PolicyEntry(group, name, agent, agent))
    return out


def parse_policy_specs(specs: list[str], env_id: str) -> list[PolicyEntry]:
    """Every spec's policies, all built (and so checked) before any evaluation runs."""
    return [entry for spec in specs for entry in policies_from_spec(spec, env_id)]
