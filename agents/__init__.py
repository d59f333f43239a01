"""Learned agents for lm_envs (the ``train`` extra: ``pip install "lm_envs[train]"``).

* :mod:`agents.wrappers`: the agent's action/observation interface (ContactCommand,
  MirrorSymmetry, RelativeObservation) and AgentInterface for behaviour cloning.
* :mod:`agents.config`: rl-zoo hyperparameters (``agents/hyperparams/ppo.yml``).
* :mod:`agents.train`: PPO training as a function (``TrainConfig``, ``train``).
* :mod:`agents.vec`: the agents on the native batched env; :func:`make_train_env`
  (also ``agents.make_train_env``) builds the SB3 VecEnv training uses.
* :mod:`agents.callbacks`: the goal curriculum and the critic warm-up.
* :mod:`agents.bc`: behaviour cloning and DAgger of the oracles.
* :mod:`agents.demos`: oracle demonstrations as Minari datasets (``demos`` extra).
* :mod:`agents.policies`: the saved-agent format, :func:`load_policy`, policy specs.
* :mod:`agents.evaluation`, :mod:`agents.report`: seeded evaluation, IQM and
  bootstrap statistics, the result tables and plots.

The command lines are in ``scripts/``.
"""
from lm_envs.extras import require

require("stable_baselines3", "train", "lm_envs' agents package")
require("torch", "train", "lm_envs' agents package")

from agents.policies import load_policy, make_agent_env, save_policy  # noqa: E402

__all__ = ["load_policy", "make_agent_env", "save_policy"]


def __getattr__(name: str):
    """``agents.make_train_env`` without importing SB3 on ``import agents``."""
    if name == "make_train_env":
        from agents.vec import make_train_env
        return make_train_env
    raise AttributeError(f"module 'agents' has no attribute {name!r}")
