"""Training callbacks: :class:`GoalCurriculum` is listed under ``callback`` in
agents/hyperparams/ppo.yml (the rl-zoo format: ``- module.Class: {kwargs}``, so
rl_zoo3 and :func:`agents.train.train` use it), as may :class:`EntropyDecay`; :class:`CriticWarmup` is added by
``train`` for runs warm-started from a clone."""
from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback


class GoalCurriculum(BaseCallback):
    """Widen the training goal distances as the agent learns.

    Training tasks start with goal displacements |goal - start| in
    (low, ``start``) [m] per slider; whenever at least ``min_episodes`` episodes
    have ended at the current level and their success rate (``info["is_success"]``)
    is >= ``threshold``, the upper bound grows by ``step`` until it reaches
    ``final`` (the default tasks' 2.0 m). Only the training envs change
    (``env.set_goal_range``); evaluation always runs on the default tasks. The
    level is logged as ``curriculum/goal_max`` and is part of a run's saved state
    (:meth:`state`, ``curriculum.json`` in the run directory): ``--resume`` continues
    at the saved level (:meth:`restore`).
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

    def state(self) -> dict[str, float]:
        """The level to save with a run (``{"goal_max": metres}``)."""
        return {"goal_max": float(self.goal_max)}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue at a saved level (from :meth:`state`); before training starts."""
        g = state.get("goal_max") if isinstance(state, dict) else None
        if not (isinstance(g, (int, float)) and not isinstance(g, bool) and self.start <= g <= self.final):
            raise ValueError(f"GoalCurriculum.restore: goal_max must be a number in [start, final] = "
                             f"[{self.start}, {self.final}] m, got {state!r}")
        self.goal_max = float(g)
        self._results.clear()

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


class EntropyDecay(BaseCallback):
    """Lower PPO's entropy coefficient linearly from ``initial`` to ``final`` between env
    steps ``start`` and ``end`` (a function of the step count, so a resumed run
    continues the same schedule). An entropy bonus keeps the exploration a curriculum
    needs alive, and the policy then leans on its own noise; without the bonus at the
    end of training the action std shrinks and the mean action must do the work itself.
    Logged as ``train/ent_coef_now``.

    Args:
        initial: the coefficient up to ``start`` (the conf file's ``ent_coef``).
        final: the coefficient from ``end`` on, >= 0.
        start, end: env steps of the decay, 0 <= start < end.
    """

    def __init__(self, initial: float = 0.01, final: float = 0.0, start: int = 1_000_000, end: int = 1_600_000,
                 verbose: int = 0):
        super().__init__(verbose)
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (initial, final, start, end))
        if not (ok and initial >= 0 and final >= 0 and 0 <= start < end):
            raise ValueError(f"EntropyDecay needs initial, final >= 0 and 0 <= start < end [env steps]; got "
                             f"initial={initial!r}, final={final!r}, start={start!r}, end={end!r}")
        self.initial, self.final, self.start, self.end = float(initial), float(final), int(start), int(end)

    def value(self, step: int) -> float:
        """The coefficient at env step ``step``."""
        k = min(1.0, max(0.0, (step - self.start) / (self.end - self.start)))
        return self.initial + k * (self.final - self.initial)

    def _set(self) -> None:
        self.model.ent_coef = self.value(self.num_timesteps)
        self.logger.record("train/ent_coef_now", self.model.ent_coef)

    def _on_training_start(self) -> None:
        self._set()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        self._set()


class CriticWarmup(BaseCallback):
    """Freeze the actor (policy net, action net, log_std) for the first ``steps`` env
    steps of a run warm-started from a clone, so that PPO's first updates follow a
    fitted value function instead of a random one (which would undo the clone).

    Args:
        steps: env steps during which only the value function learns.
    """

    def __init__(self, steps: int):
        super().__init__()
        if not (isinstance(steps, int) and steps >= 0):
            raise ValueError(f"CriticWarmup needs steps >= 0 (an int), got {steps!r}")
        self.steps, self.frozen = steps, False

    def _actor_params(self):
        p = self.model.policy
        return [*p.mlp_extractor.policy_net.parameters(), *p.action_net.parameters(), p.log_std]

    def _set(self, frozen: bool) -> None:
        for param in self._actor_params():
            param.requires_grad_(not frozen)
        if frozen != self.frozen:
            print(f"critic warm-up: actor {'frozen' if frozen else 'released'} at {self.num_timesteps:,} steps")
        self.frozen = frozen

    def _on_training_start(self) -> None:
        self._set(self.num_timesteps < self.steps)

    def _on_rollout_end(self) -> None:
        if self.frozen and self.num_timesteps >= self.steps:
            self._set(False)

    def _on_step(self) -> bool:
        return True


class BestSuccess(BaseCallback):
    """After each evaluation of an ``EvalCallback`` (its ``callback_after_eval``): call
    ``save(timesteps, success)`` when the evaluation's success rate is at least the best
    so far (the later of equals), so that a run keeps the policy of its best
    evaluation besides its last one (``TrainConfig.keep_best``). The evaluation env has
    tasks of its own (seeded ``10_000 + seed``), never the evaluation task sets, so the
    choice is model selection on held-out tasks.

    Args:
        save: ``save(model, timesteps, success)`` writes the model's current policy.
        best: the best success rate of an earlier part of the run (resume), else -1.
    """

    def __init__(self, save: Any, best: float = -1.0):
        super().__init__()
        self.save, self.best = save, float(best)

    def _on_step(self) -> bool:
        successes = getattr(self.parent, "evaluations_successes", None)
        if successes:
            success = float(sum(successes[-1]) / len(successes[-1]))
            if success >= self.best:
                self.best = success
                self.save(self.model, int(self.num_timesteps), success)
        return True
