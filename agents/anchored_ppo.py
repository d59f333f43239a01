"""PPO with a KL anchor to a reference policy, for fine-tuning a behaviour clone.

Plain PPO started from a clone of the oracle moves the clone's mean action wherever
exploration noise happens to pay, and the mean is what a deterministic agent
executes: from a weak (37 %) R3 clone the evaluation went from 20 % to 0 % while the
sampled rollouts held at 61-66 %; from the final clones success held on average but
moved both ways per seed (R1 85/96/92 % -> 92/79/99 %), and R3 switched mode 10.8
times per episode (clone 5.2, anchored 3.9, oracle 3.9; README, session 5). :class:`AnchoredPPO` adds, to PPO's loss on each
minibatch, ``anchor_coef`` times the mean KL divergence

    KL( pi_anchor(. | s) || pi_theta(. | s) )

over the rollout states ``s``, where ``pi_anchor`` is a frozen copy of the policy
the run started from. For diagonal Gaussians this is, per action dimension,
``log(sigma/sigma_a) + (sigma_a^2 + (mu_a - mu)^2) / (2 sigma^2) - 1/2``: moving the
mean by one policy std costs ``anchor_coef / 2`` nats, so PPO keeps the clone's
behaviour except where the advantages pay for a change. It is the reference-policy
KL term of KL-regularised RL (e.g. Jaques et al. 2019; the RLHF fine-tuning
objective), here in its forward direction, i.e. the expected BC loss on the
anchor's own actions.

The training loop is SB3's ``PPO.train`` (2.x) with that one term added; the model
saves and loads as a plain PPO (the anchor is not saved; ``set_anchor`` restores it
on resume).
"""
from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.utils import explained_variance
from torch.distributions import kl_divergence
from torch.nn import functional as F


class AnchoredPPO(PPO):
    """PPO whose loss adds ``anchor_coef * KL(pi_anchor || pi_theta)`` on the rollout
    states (see the module docstring). With ``anchor_coef=0`` or no anchor set it is
    PPO. Continuous (Gaussian) action spaces only."""

    def __init__(self, *args: Any, anchor_coef: float = 1.0, **kwargs: Any):
        if not np.isfinite(anchor_coef) or anchor_coef < 0:
            raise ValueError(f"AnchoredPPO: anchor_coef must be a finite number >= 0, got {anchor_coef!r}")
        self.anchor_coef = float(anchor_coef)
        self.anchor_policy: ActorCriticPolicy | None = None
        super().__init__(*args, **kwargs)
        if not isinstance(self.action_space, spaces.Box):
            raise ValueError(f"AnchoredPPO: needs a Box (Gaussian) action space, got {self.action_space}")

    def set_anchor(self, policy: ActorCriticPolicy | None = None) -> None:
        """Anchor to a frozen copy of ``policy`` (default: the current policy, i.e.
        the warm start before any PPO update)."""
        anchor = copy.deepcopy(policy if policy is not None else self.policy)
        anchor.set_training_mode(False)
        for param in anchor.parameters():
            param.requires_grad_(False)
        self.anchor_policy = anchor

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "anchor_policy"]

    def anchor_kl(self, observations: th.Tensor) -> th.Tensor:
        """Mean over ``observations`` of KL(pi_anchor || pi_theta), summed over the
        action dimensions (differentiable in the current policy)."""
        if self.anchor_policy is None:
            raise RuntimeError("AnchoredPPO.anchor_kl: no anchor; call set_anchor() first")
        with th.no_grad():
            reference = self.anchor_policy.get_distribution(observations).distribution
        current = self.policy.get_distribution(observations).distribution
        return kl_divergence(reference, current).sum(dim=-1).mean()

    def train(self) -> None:
        """SB3's PPO.train with the anchor term (the only change is marked)."""
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        if self.clip_range_vf is not None:
            clip_range_vf = self.clip_range_vf(self._current_progress_remaining)  # type: ignore[operator]
        anchored = self.anchor_policy is not None and self.anchor_coef > 0

        entropy_losses, pg_losses, value_losses, clip_fractions, anchor_losses = [], [], [], [], []
        continue_training = True
        for epoch in range(self.n_epochs):
            approx_kl_divs = []
            for rollout_data in self.rollout_buffer.get(self.batch_size):
                actions = rollout_data.actions
                values, log_prob, entropy = self.policy.evaluate_actions(rollout_data.observations, actions)
                values = values.flatten()
                advantages = rollout_data.advantages
                if self.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = th.exp(log_prob - rollout_data.old_log_prob)
                policy_loss_1 = advantages * ratio
                policy_loss_2 = advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
                policy_loss = -th.min(policy_loss_1, policy_loss_2).mean()
                pg_losses.append(policy_loss.item())
                clip_fractions.append(th.mean((th.abs(ratio - 1) > clip_range).float()).item())
                if self.clip_range_vf is None:
                    values_pred = values
                else:
                    values_pred = rollout_data.old_values + th.clamp(
                        values - rollout_data.old_values, -clip_range_vf, clip_range_vf)
                value_loss = F.mse_loss(rollout_data.returns, values_pred)
                value_losses.append(value_loss.item())
                entropy_loss = -th.mean(-log_prob) if entropy is None else -th.mean(entropy)
                entropy_losses.append(entropy_loss.item())

                loss = policy_loss + self.ent_coef * entropy_loss + self.vf_coef * value_loss
                # ---- the anchor term (the only change to SB3's loop)
                if anchored:
                    anchor_loss = self.anchor_kl(rollout_data.observations)
                    anchor_losses.append(anchor_loss.item())
                    loss = loss + self.anchor_coef * anchor_loss
                # ----

                with th.no_grad():
                    log_ratio = log_prob - rollout_data.old_log_prob
                    approx_kl_div = th.mean((th.exp(log_ratio) - 1) - log_ratio).cpu().numpy()
                    approx_kl_divs.append(approx_kl_div)
                if self.target_kl is not None and approx_kl_div > 1.5 * self.target_kl:
                    continue_training = False
                    if self.verbose >= 1:
                        print(f"Early stopping at step {epoch} due to reaching max kl: {approx_kl_div:.2f}")
                    break

                self.policy.optimizer.zero_grad()
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()

            self._n_updates += 1
            if not continue_training:
                break

        explained_var = explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten())
        self.logger.record("train/entropy_loss", np.mean(entropy_losses))
        self.logger.record("train/policy_gradient_loss", np.mean(pg_losses))
        self.logger.record("train/value_loss", np.mean(value_losses))
        self.logger.record("train/approx_kl", np.mean(approx_kl_divs))
        self.logger.record("train/clip_fraction", np.mean(clip_fractions))
        self.logger.record("train/loss", loss.item())
        self.logger.record("train/explained_variance", explained_var)
        if anchor_losses:
            self.logger.record("train/anchor_kl", np.mean(anchor_losses))
        if hasattr(self.policy, "log_std"):
            self.logger.record("train/std", th.exp(self.policy.log_std).mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/clip_range", clip_range)
        if self.clip_range_vf is not None:
            self.logger.record("train/clip_range_vf", clip_range_vf)
