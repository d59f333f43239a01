"""Training callbacks listed under ``callback`` in agents/hyperparams/ppo.yml (the
rl-zoo format: ``- module.Class: {kwargs}``), used by scripts/train_ppo.py and rl_zoo3."""
from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback


class GoalCurriculum(BaseCallback):
    """Widen the training goal distances as the agent learns.

    Training tasks start with goal displacements |goal - start| in
    (low, ``start``) [m] per slider; whenever at least ``min_episodes`` episodes
    have ended at the current level and their success rate (``info["is_success"]``)
    is >= ``threshold``, the upper bound grows by ``step`` until it reaches
    ``final`` (the default tasks' 2.0 m). Only the training envs change
    (``env.set_goal_range``); evaluation always runs on the default tasks. The
    level is logged as ``curriculum/goal_max``. On ``--resume`` it starts again
    from ``start`` and climbs back at the agent's current success rate.
    """

    def __init__(self, start: float = 0.5, step: float = 0.25, final: float = 2.0, low: float = 0.05,
                 threshold: float = 0.7, min_episodes: int = 100, verbose: int = 1):
        super().__init__(verbose)
        if not (0 <= low < start <= final) or step <= 0 or not (0 < threshold <= 1) or min_episodes < 1:
            raise ValueError(f"GoalCurriculum needs 0 <= low < start <= final, step > 0, 0 < threshold <= 1, "
                             f"min_episodes >= 1; got low={low}, start={start}, final={final}, step={step}, "
                             f"threshold={threshold}, min_episodes={min_episodes}")
        self.low, self.start, self.step, self.final = low, start, step, final
        self.threshold, self.min_episodes = threshold, min_episodes
        self.goal_max = start
        self._results: list[bool] = []

    def _apply(self) -> None:
        self.training_env.env_method("set_goal_range", (self.low, self.goal_max))
        self.logger.record("curriculum/goal_max", self.goal_max)

    def _on_training_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done:
                self._results.append(bool(info.get("is_success", False)))
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("curriculum/goal_max", self.goal_max)
        if self.goal_max >= self.final or len(self._results) < self.min_episodes:
            return
        rate = sum(self._results[-self.min_episodes:]) / self.min_episodes
        if rate >= self.threshold:
            self.goal_max = min(self.final, self.goal_max + self.step)
            self._results.clear()
            self._apply()
            if self.verbose:
                print(f"curriculum: success {rate:.0%} -> goal distances up to {self.goal_max:.2f} m "
                      f"at {self.num_timesteps:,} steps")


class ActionStdSchedule(BaseCallback):
    """Set the Gaussian policy's action std by a schedule instead of learning it.

    The std goes geometrically from ``start`` to ``end`` over the run (by SB3's
    progress, so ``--resume`` continues it) and is set before each rollout, so each
    rollout and the update after it use one std. PPO optimises the *sampled*
    policy; with a fixed std of 0.3 the fine-tuned clones solve 94-99 % of the tasks
    sampled but 81-89 % with the mean action. Shrinking the noise makes the policy PPO
    optimises converge on the one a deterministic agent executes (and PPO's ratio
    clip bounds each update's change of the mean to a fraction of the std). Logged as
    ``train/std_schedule``. Needs a state-independent ``log_std`` (SB3's default
    Gaussian policy, not gSDE).
    """

    def __init__(self, start: float, end: float, verbose: int = 0):
        super().__init__(verbose)
        if not (start > 0 and end > 0):
            raise ValueError(f"ActionStdSchedule needs start > 0 and end > 0, got start={start}, end={end}")
        self.start, self.end = float(start), float(end)

    def std(self, progress_remaining: float) -> float:
        done = min(max(1.0 - progress_remaining, 0.0), 1.0)
        return self.start * (self.end / self.start) ** done

    def _set(self) -> None:
        import numpy as np
        import torch

        log_std = getattr(self.model.policy, "log_std", None)
        if not isinstance(log_std, torch.nn.Parameter) or getattr(self.model, "use_sde", False):
            raise ValueError("ActionStdSchedule needs a Gaussian policy with a log_std parameter (not gSDE)")
        std = self.std(self.model._current_progress_remaining)
        with torch.no_grad():
            log_std.fill_(float(np.log(std)))
        log_std.requires_grad_(False)
        self.logger.record("train/std_schedule", std)

    def _on_training_start(self) -> None:
        self._set()

    def _on_rollout_start(self) -> None:
        self._set()

    def _on_rollout_end(self) -> None:
        # another callback (CriticWarmup's release) may have re-enabled its gradient
        self.model.policy.log_std.requires_grad_(False)

    def _on_step(self) -> bool:
        return True
