"""Behaviour cloning of oracle demonstrations into an SB3 ActorCriticPolicy.

Written here because the `imitation` package pins SB3 2.2 and gymnasium 0.29.
The loss is the negative log-likelihood of the demonstrated actions under the
policy's Gaussian (as imitation's BC), minus a small entropy bonus; observations
are normalised with statistics of the demonstrations, saved as a VecNormalize so
that PPO can start from the cloned policy (scripts/train_ppo.py --bc-warmstart).
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd


@dataclass
class BCResult:
    policy: ActorCriticPolicy
    obs_rms: RunningMeanStd
    losses: list[float]


def make_policy(observation_space: gym.spaces.Space, action_space: gym.spaces.Space,
                policy_kwargs: dict | None = None, lr: float = 3e-4) -> ActorCriticPolicy:
    return ActorCriticPolicy(observation_space, action_space, lambda _: lr, **(policy_kwargs or {}))


def behaviour_clone(observations: np.ndarray, actions: np.ndarray, observation_space: gym.spaces.Space,
                    action_space: gym.spaces.Space, policy_kwargs: dict | None = None, epochs: int = 30,
                    batch_size: int = 256, lr: float = 1e-3, ent_weight: float = 1e-3, seed: int = 0,
                    log_every: int = 5) -> BCResult:
    """Fit a policy to (observation, action) pairs. Returns the policy, the
    observation statistics it expects (normalised inputs) and the loss per epoch."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    obs = np.asarray(observations, dtype=np.float64)
    act = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
    if len(obs) != len(act) or len(obs) == 0:
        raise ValueError(f"need as many observations as actions (> 0), got {len(obs)} and {len(act)}")
    rms = RunningMeanStd(shape=obs.shape[1:])
    rms.update(obs)
    norm = np.clip((obs - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10).astype(np.float32)
    policy = make_policy(observation_space, action_space, policy_kwargs, lr)
    policy.set_training_mode(True)
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    x_all, y_all = torch.as_tensor(norm), torch.as_tensor(act)
    losses = []
    for epoch in range(epochs):
        order = rng.permutation(len(norm))
        total, n = 0.0, 0
        for i in range(0, len(order), batch_size):
            idx = torch.as_tensor(order[i:i + batch_size])
            _, log_prob, entropy = policy.evaluate_actions(x_all[idx], y_all[idx])
            loss = -log_prob.mean() - ent_weight * entropy.mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += loss.item() * len(idx)
            n += len(idx)
        losses.append(total / n)
        if log_every and (epoch % log_every == 0 or epoch == epochs - 1):
            print(f"  bc epoch {epoch + 1}/{epochs}: loss {losses[-1]:.4f}", flush=True)
    policy.set_training_mode(False)
    return BCResult(policy, rms, losses)


class NormalisedPolicy:
    """A policy that normalises raw observations first (what evaluation needs)."""

    def __init__(self, policy: ActorCriticPolicy, obs_rms: RunningMeanStd | None, clip: float = 10.0):
        self.policy, self.obs_rms, self.clip = policy, obs_rms, clip

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.obs_rms is not None:
            obs = np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + 1e-8), -self.clip, self.clip)
        action, _ = self.policy.predict(obs.astype(np.float32), deterministic=deterministic)
        return action, state

    def reset(self) -> None:
        pass


def save_bc(result: BCResult, path: str) -> None:
    """Save the policy (SB3 format) and its observation statistics beside it."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    result.policy.save(path)
    np.savez(path + ".obs_rms.npz", mean=result.obs_rms.mean, var=result.obs_rms.var,
             count=result.obs_rms.count)


def load_bc(path: str) -> NormalisedPolicy:
    policy = ActorCriticPolicy.load(path, device="cpu")
    data = np.load(path + ".obs_rms.npz")
    rms = RunningMeanStd(shape=data["mean"].shape)
    rms.mean, rms.var, rms.count = data["mean"], data["var"], float(data["count"])
    return NormalisedPolicy(policy, rms)
