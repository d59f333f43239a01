"""Behaviour cloning of oracle demonstrations into an SB3 ActorCriticPolicy.

Written here because the `imitation` package pins SB3 2.2 and gymnasium 0.29.
The loss is the negative log-likelihood of the demonstrated actions under the
policy's Gaussian (as imitation's BC), minus a small entropy bonus, with a cosine
learning-rate decay; observations are normalised with statistics of the
demonstrations, saved beside the policy so that PPO can start from the cloned
policy (scripts/train_ppo.py --bc-warmstart).

:func:`dagger` (Ross et al. 2011) then reduces plain BC's compounding error: it runs the learner (mixed with the expert with probability beta), has the
expert label every visited state, aggregates and refits. The oracles are
closed-loop planners, so they label any state the learner reaches.

Precision matters here: the contact-mode command that brakes a slider from 5 cm
out is 0.02-0.06 of the action range (friction bounds the deceleration;
docs/experiments.md), so the fit needs many more gradient steps than the
mode choice does.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.running_mean_std import RunningMeanStd

from agents.netformat import FrozenRunningMeanStd  # noqa: F401  (the saved-agent format's; re-exported)
from agents.policies import NormalisedPolicy, save_policy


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
                    log_every: int = 5, policy: ActorCriticPolicy | None = None,
                    obs_rms: RunningMeanStd | None = None) -> BCResult:
    """Fit a policy to (observation, action) pairs. Returns the policy, the
    observation statistics it expects (normalised inputs) and the loss per epoch.

    ``policy`` and ``obs_rms`` continue an earlier fit (DAgger); otherwise a new
    policy is made and the statistics are those of ``observations``. The learning
    rate decays from ``lr`` to 0 along a cosine over the epochs.
    """
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    obs = np.asarray(observations, dtype=np.float64)
    act = np.clip(np.asarray(actions, dtype=np.float32), -1.0, 1.0)
    if len(obs) != len(act) or len(obs) == 0:
        raise ValueError(f"need as many observations as actions (> 0), got {len(obs)} and {len(act)}")
    if epochs < 1 or batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1, got {epochs} and {batch_size}")
    if obs_rms is None:
        rms = RunningMeanStd(shape=obs.shape[1:])
        rms.update(obs)
    else:
        rms = obs_rms
    norm = np.clip((obs - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10).astype(np.float32)
    if policy is None:
        policy = make_policy(observation_space, action_space, policy_kwargs, lr)
    policy.set_training_mode(True)
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    steps_per_epoch = -(-len(norm) // batch_size)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs * steps_per_epoch)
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
            sched.step()
            total += loss.item() * len(idx)
            n += len(idx)
        losses.append(total / n)
        if log_every and (epoch % log_every == 0 or epoch == epochs - 1):
            print(f"  bc epoch {epoch + 1}/{epochs}: loss {losses[-1]:.4f}", flush=True)
    policy.set_training_mode(False)
    return BCResult(policy, rms, losses)


@dataclass
class DaggerResult:
    result: BCResult
    observations: np.ndarray
    actions: np.ndarray
    history: list[dict]     # per iteration: beta, pairs, success of its (mixed) rollouts


def _fit_view(env: gym.Env, interface: Any) -> tuple[Callable, Any, Any]:
    """(pairs -> fit pairs, observation space, action space) of the fits: the env's own,
    or the agent interface's."""
    if interface is None:
        return (lambda o, a: (o, a)), env.observation_space, env.action_space
    return interface.pairs, interface.observation_space, interface.action_space


def dagger(make_env: Callable[[], gym.Env], expert: Any, observations: np.ndarray, actions: np.ndarray,
           iterations: int = 4, episodes: int = 50, beta: float = 0.5, epochs: int = 200,
           refit_epochs: int = 60, policy_kwargs: dict | None = None, seed0: int = 2_000_000,
           seed: int = 0, log: Callable[[str], None] | None = print, interface: Any = None,
           replan: bool = False, **bc_kwargs: Any) -> DaggerResult:
    """DAgger from expert demonstrations ``(observations, actions)``.

    Fits BC (``epochs``), then per iteration i = 1..iterations runs ``episodes``
    tasks (reset(seed=seed0 + ...), kept apart from the evaluation task sets) where
    each step executes the expert's action with probability beta**i and the
    learner's mean action otherwise; the expert (an SB3-style policy with
    ``predict(obs, episode_start=...)`` and ``reset()``, e.g. an oracle) labels
    every step; the aggregate is refitted for ``refit_epochs`` from the current
    policy. The observation statistics stay those of the demonstrations.

    ``replan``: label each visited state with ``expert.label(obs)``, the oracle planned
    afresh from that state alone (``baselines.BatchedOracle.label``), instead of the
    expert following its own plan of the episode; needed where the learner leaves the
    states that plan expects. A label costs a plan: measured 0.2-0.3 ms (kinematic
    oracles), 5 / 40 ms (dynamic, R1 / R3), 120 / 280 ms (geometric, R1 / R3).

    ``interface`` (an :class:`agents.wrappers.AgentInterface`) clones into the
    agent's parametrisation: demonstrations, rollouts and labels stay raw env
    observations and actions (returned so), the fits see them through the interface,
    and the learner's actions go through it to the env.
    """
    if iterations < 0 or episodes < 1 or not (0.0 <= beta <= 1.0):
        raise ValueError(f"need iterations >= 0, episodes >= 1 and 0 <= beta <= 1, got "
                         f"{iterations}, {episodes}, {beta}")
    env = make_env()
    rng = np.random.default_rng(seed)
    obs_all = np.asarray(observations, dtype=np.float64)
    act_all = np.asarray(actions, dtype=np.float32)
    to_agent, obs_space, act_space = _fit_view(env, interface)
    fit_obs, fit_act = to_agent(obs_all, act_all)
    res = behaviour_clone(fit_obs, fit_act, obs_space, act_space, policy_kwargs,
                          epochs=epochs, seed=seed, log_every=0, **bc_kwargs)
    history: list[dict] = []
    for it in range(1, iterations + 1):
        b = beta ** it
        learner = NormalisedPolicy(res.policy, res.obs_rms)
        new_obs, new_act, solved = _dagger_round(env, expert, learner, interface, b, rng, replan,
                                                 [seed0 + (it - 1) * episodes + k for k in range(episodes)])
        obs_all, act_all = np.concatenate([obs_all, new_obs]), np.concatenate([act_all, new_act])
        o, a = to_agent(new_obs, new_act)
        fit_obs, fit_act = np.concatenate([fit_obs, o]), np.concatenate([fit_act, a])
        history.append({"iteration": it, "beta": b, "pairs": len(obs_all), "rollout_success": solved / episodes})
        if log:
            log(f"  dagger {it}/{iterations}: beta {b:.3f}, rollouts solved {solved}/{episodes}, "
                f"{len(obs_all)} pairs; refitting")
        res = behaviour_clone(fit_obs, fit_act, obs_space, act_space, policy_kwargs,
                              epochs=refit_epochs, seed=seed + it, log_every=0, policy=res.policy,
                              obs_rms=res.obs_rms, **bc_kwargs)
    env.close()
    return DaggerResult(res, obs_all, act_all, history)


def _dagger_round(env: gym.Env, expert: Any, learner: Any, interface: Any, beta: float, rng: np.random.Generator,
                  replan: bool, seeds: list[int]) -> tuple[np.ndarray, np.ndarray, int]:
    """One DAgger round: an episode per seed, each step the expert's action with
    probability ``beta`` and the learner's mean action otherwise, every state labelled
    by the expert. Returns the raw observations, the labels and the episodes solved."""
    new_obs, new_act, solved = [], [], 0
    for s in seeds:
        obs, _ = env.reset(seed=s)
        expert.reset()
        start = True
        while True:
            if replan:
                label = expert.label(obs)
            else:
                label, _ = expert.predict(obs, episode_start=np.array([start]), deterministic=True)
            start = False
            new_obs.append(obs)
            new_act.append(label)
            if rng.random() < beta:
                action = label
            elif interface is None:
                action = learner.predict(obs)[0]
            else:
                action = interface.env_action(obs, learner.predict(interface.observation(obs))[0])
            obs, _, term, trunc, info = env.step(action)
            if term or trunc:
                break
        solved += bool(info["is_success"])
    return np.asarray(new_obs, dtype=np.float64), np.asarray(new_act, dtype=np.float32), solved


def save_bc(result: BCResult, directory: str, env_id: str, env_wrapper: list | None,
            max_episode_steps: int | None = None, **extra: Any) -> dict:
    """Save a clone as a saved agent (:func:`agents.policies.save_policy`, algo "bc")."""
    return save_policy(directory, result.policy, result.obs_rms, "bc", env_id, env_wrapper, max_episode_steps,
                       **extra)


def clone_setup(env_id: str, expert: str = "feedback", conf_file: str | None = None) -> tuple[dict, dict]:
    """(env kwargs, PPO hyperparameter entry) of a clone of ``expert``: the env in the
    expert's control (``baselines.oracle_env_kwargs``: the dynamic oracle acts in torque
    control) and the conf file's entry for that control, whose network and agent
    interface (``env_wrapper``) the clone gets."""
    from agents.config import DEFAULT_HYPERPARAMS, load_hyperparams
    from baselines import oracle_env_kwargs

    env_kwargs = oracle_env_kwargs(expert)
    return env_kwargs, load_hyperparams(env_id, conf_file or DEFAULT_HYPERPARAMS,
                                        control=env_kwargs.get("control", "mode"))


def clone_oracle(env_id: str, observations: np.ndarray, actions: np.ndarray, expert: str = "feedback",
                 dagger_iterations: int = 4, dagger_episodes: int = 50, epochs: int = 150, refit_epochs: int = 50,
                 seed: int = 0, conf_file: str | None = None, log: Callable[[str], None] | None = print,
                 replan: bool = False) -> DaggerResult:
    """The project's cloning recipe: BC on oracle demonstrations, then DAgger with the
    same oracle as labeller (``replan``: its fresh plan from each visited state), in
    PPO's network and agent interface (the conf file's entry for the expert's control,
    :func:`clone_setup`), so that PPO can start from the clone
    (``TrainConfig.bc_warmstart``). ``dagger_iterations=0`` is plain BC: the recipe of
    the dynamic oracle, whose labels off its own trajectory cost success
    (docs/experiments.md)."""
    from agents.config import episode_limit
    from agents.wrappers import AgentInterface
    from baselines import make_oracle

    env_kwargs, hp = clone_setup(env_id, expert, conf_file)
    limit = episode_limit(env_id)
    iface = AgentInterface(env_id, hp["env_wrapper"], env_kwargs) if hp["env_wrapper"] else None
    return dagger(lambda: gym.make(env_id, max_episode_steps=limit, **env_kwargs), make_oracle(env_id, expert),
                  observations, actions, iterations=dagger_iterations, episodes=dagger_episodes, epochs=epochs,
                  refit_epochs=refit_epochs, policy_kwargs=hp["kwargs"].get("policy_kwargs"), seed=seed,
                  interface=iface, log=log, replan=replan)
