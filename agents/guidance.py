"""Oracle guidance for PPO: DAgger labels on the states the policy's own mean action
visits, fitted by an auxiliary loss next to PPO's.

PPO optimises the sampled policy; evaluation runs its mean action, which can settle at
fixed points that the sampled policy leaves by its noise (docs/experiments.md: R3's
one-switch fixed points). :class:`GuidedPPO` closes that gap with the oracles as
teachers: every ``GuidanceConfig.every`` env steps it runs ``episodes`` training tasks
with the current mean action, labels every visited state with the oracle's action
planned from that state (``baselines.BatchedOracle.label``, mapped into the agent's
parametrisation by :class:`agents.wrappers.AgentInterface`), and after each PPO update
takes ``steps`` gradient steps of ``coef * |mean action - label|^2`` on pairs drawn from
the labels gathered so far (a FIFO buffer). The action std is left to PPO. The label
episodes use their own task seeds (``GUIDE_SEED0``), apart from the evaluation task sets.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from lm_envs.extras import require

require("stable_baselines3", "train", "agents.guidance")

import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecNormalize  # noqa: E402

GUIDE_SEED0 = 2_500_000     # task seeds of the label episodes: run seed * 100_000 + round * episodes + k on top
GUIDE_METHODS = ("feedback", "stroke", "dynamic", "geometric")
STALL_TOL = 1e-5            # largest change of any observation entry in a step that still counts as holding still


@dataclass(frozen=True)
class GuidanceConfig:
    """Oracle guidance of one PPO run (:class:`GuidedPPO`).

    Args:
        oracle: the labelling oracle (``baselines.make_oracle`` method): ``"feedback"``
            (mode control), ``"dynamic"`` (torque control), ``"geometric"`` (obstacle ids).
        coef: weight of the label loss (mean squared error of the mean action, in the
            agent's action units) against PPO's loss.
        every: env steps between labelling rounds.
        episodes: mean-action episodes labelled per round.
        buffer: labelled pairs kept (the oldest are dropped first).
        batch_size: pairs per gradient step of the label loss.
        steps: gradient steps of the label loss after each PPO update.
        stall_steps: 0: label every visited state; k > 0: only states the mean action
            has held still for k steps or more (the observation unchanged within
            ``STALL_TOL``): its fixed points, where the sampled policy's noise decides.
    """

    oracle: str = "feedback"
    coef: float = 1.0
    every: int = 50_000
    episodes: int = 4
    buffer: int = 200_000
    batch_size: int = 256
    steps: int = 20
    stall_steps: int = 0

    def __post_init__(self) -> None:
        if self.oracle not in GUIDE_METHODS:
            raise ValueError(f"GuidanceConfig.oracle={self.oracle!r} is not valid; choose one of {list(GUIDE_METHODS)}")
        if not (isinstance(self.coef, (int, float)) and math.isfinite(self.coef) and self.coef > 0):
            raise ValueError(f"GuidanceConfig.coef must be a finite number > 0, got {self.coef!r}")
        for name in ("every", "episodes", "buffer", "batch_size", "steps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"GuidanceConfig.{name} must be an int >= 1, got {v!r}")
        if isinstance(self.stall_steps, bool) or not isinstance(self.stall_steps, int) or self.stall_steps < 0:
            raise ValueError(f"GuidanceConfig.stall_steps must be an int >= 0, got {self.stall_steps!r}")

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, fields: dict[str, Any]) -> GuidanceConfig:
        """From a dict of fields (a conf file, hyperparams.json); unknown names raise a
        ValueError listing the valid ones."""
        unknown = sorted(set(fields) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"guidance fields {unknown} are not known; valid: {sorted(cls.__dataclass_fields__)}")
        return cls(**fields)


class LabelBuffer:
    """Labelled (agent observation, agent action) pairs, first in first out."""

    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.obs: np.ndarray | None = None
        self.act: np.ndarray | None = None

    def __len__(self) -> int:
        return 0 if self.obs is None else len(self.obs)

    def add(self, obs: np.ndarray, act: np.ndarray) -> None:
        if len(obs) == 0:
            return
        if self.obs is None:
            self.obs, self.act = np.asarray(obs, np.float32), np.asarray(act, np.float32)
        else:
            self.obs = np.concatenate([self.obs, np.asarray(obs, np.float32)])[-self.capacity:]
            self.act = np.concatenate([self.act, np.asarray(act, np.float32)])[-self.capacity:]


class OracleLabeller:
    """Mean-action episodes of a policy on raw envs, every state labelled by an oracle.

    Args:
        env_id: the registered id the agent trains on.
        env_wrapper: the agent's env_wrapper list (its parametrisation).
        env_kwargs: ``gym.make`` arguments (e.g. ``{"control": "torque"}``).
        max_episode_steps: the RL episode limit.
        method: the oracle (``GuidanceConfig.oracle``).
    """

    def __init__(self, env_id: str, env_wrapper: list | None, env_kwargs: dict | None, max_episode_steps: int,
                 method: str):
        from agents.wrappers import AgentInterface
        from baselines import make_oracle

        self.env = gym.make(env_id, max_episode_steps=max_episode_steps, **(env_kwargs or {}))
        self.interface = AgentInterface(env_id, env_wrapper)
        self.oracle = make_oracle(self.env, method)

    def collect(self, act: Callable[[np.ndarray], np.ndarray], seeds: list[int], stall_steps: int = 0
                ) -> tuple[np.ndarray, np.ndarray, float]:
        """(agent observations, agent labels, success rate) of one episode per seed with
        ``act`` (agent observation -> agent action) choosing the actions; with
        ``stall_steps`` > 0 only the states held still that long are labelled."""
        obs_out, act_out, solved = [], [], 0
        ui = self.interface
        for seed in seeds:
            obs, _ = self.env.reset(seed=seed)
            prev, still = None, 0
            while True:
                still = still + 1 if prev is not None and np.max(np.abs(obs - prev)) <= STALL_TOL else 0
                agent_obs = ui.observation(obs)
                if still >= stall_steps:
                    obs_out.append(agent_obs)
                    act_out.append(ui.agent_action(obs, self.oracle.label(obs)))
                prev = obs
                obs, _, term, trunc, info = self.env.step(ui.env_action(obs, act(agent_obs)))
                if term or trunc:
                    solved += bool(info.get("is_success", False))
                    break
        return np.asarray(obs_out, np.float32), np.asarray(act_out, np.float32), solved / max(1, len(seeds))


class GuidedPPO(PPO):
    """PPO with oracle guidance (module docstring). Set :attr:`guidance` and
    :attr:`labeller` before :meth:`learn` (``agents.train`` does); without them it is
    PPO. Saved and loaded as a PPO model (the labels are not saved: a resumed run
    labels afresh)."""

    guidance: GuidanceConfig | None = None
    labeller: OracleLabeller | None = None

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "labeller", "labels", "_guide_rng"]

    def train(self) -> None:
        g = self.guidance
        if g is not None and self.labeller is not None:
            self._label_round(g)
        super().train()
        if g is not None and len(getattr(self, "labels", ())):
            self._fit_labels(g)

    def _normalise(self, obs: np.ndarray) -> np.ndarray:
        env = self.get_env()
        while env is not None and not isinstance(env, VecNormalize):
            env = getattr(env, "venv", None)
        return env.normalize_obs(obs) if env is not None else obs

    def _label_round(self, g: GuidanceConfig) -> None:
        if not hasattr(self, "labels"):
            self.labels, self._next_label, self._rounds = LabelBuffer(g.buffer), 0, 0
        if self.num_timesteps < self._next_label:
            return
        base = GUIDE_SEED0 + (self.seed or 0) * 100_000 + self._rounds * g.episodes
        seeds = [base + k for k in range(g.episodes)]

        def act(agent_obs: np.ndarray) -> np.ndarray:
            return self.policy.predict(self._normalise(agent_obs[None]), deterministic=True)[0][0]

        obs, labels, success = self.labeller.collect(act, seeds, g.stall_steps)
        self.labels.add(obs, labels)
        self._rounds += 1
        self._next_label = self.num_timesteps + g.every
        self.logger.record("guidance/mean_action_success", success)
        self.logger.record("guidance/labels", len(self.labels))

    def _fit_labels(self, g: GuidanceConfig) -> None:
        rng = getattr(self, "_guide_rng", None)
        if rng is None:
            rng = self._guide_rng = np.random.default_rng(self.seed)
        n = len(self.labels)
        self.policy.set_training_mode(True)
        total = 0.0
        for _ in range(g.steps):
            idx = rng.integers(n, size=min(g.batch_size, n))
            obs = torch.as_tensor(self._normalise(self.labels.obs[idx]), device=self.device)
            act = torch.as_tensor(self.labels.act[idx], device=self.device)
            mean = self.policy.get_distribution(obs).distribution.mean
            loss = g.coef * ((mean - act) ** 2).sum(dim=1).mean()
            self.policy.optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
            total += loss.item()
        self.policy.set_training_mode(False)
        self.logger.record("guidance/label_loss", total / g.steps)
