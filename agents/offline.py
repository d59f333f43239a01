"""Offline RL on the teachers' datasets with d3rlpy (the ``offline`` extra): BC, IQL,
TD3+BC and CQL trained on a Minari dataset of :mod:`agents.datasets`, saved in this
project's saved-agent format, evaluated by ``lm-envs evaluate`` like every other agent.

* **Aligned transitions** come from :func:`agents.datasets.transitions` (d3rlpy's own
  ``get_minari`` shifts episode k by k steps).
* **The agent's parametrisation**: with ``OfflineConfig.interface`` (default) the
  transitions are mapped through the env id's PPO agent interface
  (:class:`agents.wrappers.AgentInterface`: mirror, relative observation, leaf-speed
  command), so an offline agent acts through the same ``env_wrapper`` as PPO, SAC and
  the clones, which ``agent.json`` records.
* **Saved as data**: every d3rlpy actor here is ``tanh(fc(relu(... relu(W x))))`` on
  standardised observations, which is SB3's TD3 actor; its weights go into a
  ``TD3Actor`` (``agents.netformat``) and the scaler into ``obs_rms.npz``. d3rlpy's own
  files (pickled configs) are not kept. :func:`export_check` compares the saved agent's
  actions with d3rlpy's ``predict`` on the dataset's observations.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lm_envs.extras import require

OFFLINE_ALGOS = ("bc", "iql", "td3_bc", "cql")
SCALER_EPS = 1e-3        # d3rlpy's StandardObservationScaler: (x - mean) / (std + eps)


@dataclass(frozen=True)
class OfflineConfig:
    """One offline training run.

    Args:
        algo: one of :data:`OFFLINE_ALGOS` (d3rlpy's BC, IQL, TD3+BC, CQL).
        dataset_id: a Minari dataset of :mod:`agents.datasets`, e.g.
            ``"lm_envs/R1/feedback-expert-v0"``.
        steps: gradient steps.
        seed: d3rlpy's seed.
        batch_size: transitions per gradient step.
        hidden: the actor's (and critics') hidden layer sizes.
        interface: learn in the PPO agent interface of the dataset's env id.
        obs_clip: the saved agent clips its normalised observations to
            [-obs_clip, obs_clip] (``agent.json``'s ``obs_clip``); None acts exactly
            as d3rlpy's own ``predict`` (its scaler does not clip). In torque control
            a slip takes the velocities far outside the expert's data, and there a
            clip of 10 (SB3 VecNormalize's) raised BC and IQL by 5-18 points
            (``docs/experiments.md``).
    """

    algo: str
    dataset_id: str
    steps: int = 20_000
    seed: int = 0
    batch_size: int = 256
    hidden: tuple[int, ...] = (256, 256)
    interface: bool = True
    obs_clip: float | None = None

    def __post_init__(self) -> None:
        c = self.obs_clip
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float)) or not math.isfinite(c)
                              or c <= 0):
            raise ValueError(f"OfflineConfig.obs_clip must be None (no clip) or a number > 0, got {c!r}")
        if self.algo not in OFFLINE_ALGOS:
            raise ValueError(f"OfflineConfig.algo={self.algo!r} is not valid; choose one of {list(OFFLINE_ALGOS)}")
        for name in ("steps", "batch_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"OfflineConfig.{name} must be an int >= 1, got {v!r}")
        if not (self.hidden and all(isinstance(h, int) and 1 <= h <= 4096 for h in self.hidden)):
            raise ValueError(f"OfflineConfig.hidden must be layer sizes in [1, 4096], got {self.hidden!r}")


def agent_transitions(dataset: Any, env_id: str, env_wrapper: list | None) -> dict[str, np.ndarray]:
    """:func:`agents.datasets.transitions` in the agent's parametrisation of ``env_wrapper``
    (observations and next observations as the agent sees them, env actions mapped
    back into agent actions)."""
    from agents.datasets import transitions
    from agents.wrappers import AgentInterface

    t = transitions(dataset)
    if not env_wrapper:
        return t
    ui = AgentInterface(env_id, env_wrapper)
    obs, act = ui.pairs(t["observations"], t["actions"])
    nxt = np.asarray([ui.observation(x) for x in t["next_observations"]], dtype=np.float64)
    return {**t, "observations": obs, "actions": act, "next_observations": nxt}


def _algo(cfg: OfflineConfig, d3rlpy: Any) -> Any:
    enc = d3rlpy.models.VectorEncoderFactory(hidden_units=list(cfg.hidden))
    common = dict(batch_size=cfg.batch_size, observation_scaler=d3rlpy.preprocessing.StandardObservationScaler())
    if cfg.algo == "bc":
        return d3rlpy.algos.BCConfig(encoder_factory=enc, policy_type="deterministic", **common).create(device="cpu:0")
    nets = dict(actor_encoder_factory=enc, critic_encoder_factory=enc)
    if cfg.algo == "iql":
        return d3rlpy.algos.IQLConfig(value_encoder_factory=enc, **nets, **common).create(device="cpu:0")
    if cfg.algo == "td3_bc":
        return d3rlpy.algos.TD3PlusBCConfig(**nets, **common).create(device="cpu:0")
    return d3rlpy.algos.CQLConfig(**nets, **common).create(device="cpu:0")


def _actor_module(algo: Any) -> Any:
    """The fitted policy network (BC's imitator, the others' policy)."""
    modules = algo.impl.modules
    return modules.imitator if hasattr(modules, "imitator") else modules.policy


def _td3_actor(algo: Any, observation_space: Any, action_space: Any, hidden: tuple[int, ...]) -> Any:
    """SB3's TD3 actor with the weights of the d3rlpy policy (encoder layers, then the
    mean head), the same function up to the observation scaling."""
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from stable_baselines3.td3.policies import Actor

    src = _actor_module(algo)
    linear = [m for m in src._encoder._layers if isinstance(m, torch.nn.Linear)]
    head = src._fc if hasattr(src, "_fc") else src._mu
    actor = Actor(observation_space, action_space, list(hidden), FlattenExtractor(observation_space),
                  int(observation_space.shape[0]), activation_fn=torch.nn.ReLU, normalize_images=False)
    dst = [m for m in actor.mu if isinstance(m, torch.nn.Linear)]
    if len(dst) != len(linear) + 1:
        raise RuntimeError(f"the d3rlpy policy has {len(linear)} hidden layers, the actor {len(dst) - 1}")
    with torch.no_grad():
        for d, s in zip(dst, [*linear, head]):
            d.weight.copy_(s.weight.detach().cpu())
            d.bias.copy_(s.bias.detach().cpu())
    actor.set_training_mode(False)
    return actor


def _obs_rms(algo: Any) -> Any:
    """The observation scaler as this project's statistics: sqrt(var + 1e-8) = std + eps."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    scaler = algo.observation_scaler
    mean, std = np.asarray(scaler.mean, np.float64), np.asarray(scaler.std, np.float64)
    rms = RunningMeanStd(shape=mean.shape)
    rms.mean, rms.var, rms.count = mean, (std + SCALER_EPS) ** 2 - 1e-8, 1.0
    return rms


def train_offline(cfg: OfflineConfig, out_dir: str, log: Any = print) -> dict[str, Any]:
    """Fit ``cfg.algo`` on ``cfg.dataset_id`` and save the actor as a saved agent in
    ``out_dir`` (``algo`` = ``cfg.algo``); returns a summary (steps, wall time, the
    export check)."""
    d3rlpy = require("d3rlpy", "offline", "offline RL")
    minari = require("minari", "offline", "offline RL datasets")
    import gymnasium as gym

    from agents.config import episode_limit, load_hyperparams
    from agents.datasets import dataset_info
    from agents.policies import save_policy

    import torch

    torch.set_num_threads(1)      # small MLPs: one thread per process is fastest (and runs share the cores)
    dataset = minari.load_dataset(cfg.dataset_id)
    info = dataset_info(dataset)
    env_id = info["env_id"]
    control = (info.get("env_kwargs") or {}).get("control", "mode")
    wrapper = load_hyperparams(env_id, control=control)["env_wrapper"] if cfg.interface else []
    t = agent_transitions(dataset, env_id, wrapper)
    mdp = d3rlpy.dataset.MDPDataset(observations=t["observations"].astype(np.float32),
                                    actions=t["actions"].astype(np.float32), rewards=t["rewards"],
                                    terminals=t["terminals"].astype(np.float32),
                                    timeouts=(t["timeouts"] & ~t["terminals"]).astype(np.float32))
    d3rlpy.seed(cfg.seed)
    algo = _algo(cfg, d3rlpy)
    t0 = time.time()
    per_epoch = max(1, min(cfg.steps, 5_000))
    for epoch, _ in algo.fitter(mdp, n_steps=cfg.steps, n_steps_per_epoch=per_epoch, show_progress=False,
                                logger_adapter=d3rlpy.logging.NoopAdapterFactory(), save_interval=10 ** 9):
        if log:
            log(f"  {cfg.algo} on {cfg.dataset_id}: {epoch * per_epoch:,}/{cfg.steps:,} steps")
    wall = time.time() - t0
    from agents.wrappers import wrapper_fn
    env = gym.make(env_id, **(info.get("env_kwargs") or {}))
    env = wrapper_fn(wrapper)(env) if wrapper else env
    actor = _td3_actor(algo, env.observation_space, env.action_space, cfg.hidden)
    rms = _obs_rms(algo)
    err = export_check(algo, actor, rms, t["observations"][: min(2000, len(t["observations"]))])
    meta = save_policy(out_dir, actor, rms, cfg.algo, env_id, wrapper, episode_limit(env_id),
                       env_kwargs=info.get("env_kwargs") or {}, dataset=cfg.dataset_id, offline=asdict(cfg),
                       transitions=int(len(t["actions"])),
                       obs_clip=None if cfg.obs_clip is None else float(cfg.obs_clip))
    return {"algo": cfg.algo, "dataset": cfg.dataset_id, "steps": cfg.steps, "wall_time_s": wall,
            "transitions": int(len(t["actions"])), "export_max_error": err, "agent": meta}


def export_check(algo: Any, actor: Any, rms: Any, observations: np.ndarray) -> float:
    """Largest difference between d3rlpy's actions and the exported actor's on
    ``observations`` (float32 rounding: the agent is saved with ``obs_clip`` null, as
    d3rlpy's scaler does not clip)."""
    from agents.policies import NormalisedPolicy

    obs = np.asarray(observations, np.float32)
    ours = NormalisedPolicy(actor, rms, clip=None).predict(obs, deterministic=True)[0]
    theirs = np.clip(algo.predict(obs), -1.0, 1.0)
    err = float(np.max(np.abs(ours - theirs))) if len(obs) else 0.0
    if not math.isfinite(err) or err > 1e-3:
        raise RuntimeError(f"the exported actor differs from d3rlpy's predict by {err} (expected float rounding)")
    return err


def offline_run_dir(out: str, cfg: OfflineConfig) -> str:
    """``<out>/<env-family>/<algo>-<dataset kind>/seed<k>`` of a dataset id
    ``lm_envs/<family>/<method>-<kind>-v0``."""
    _, family, name = cfg.dataset_id.split("/")
    return os.path.join(out, family, f"{cfg.algo}-{name.rsplit('-v', 1)[0]}", f"seed{cfg.seed}")
