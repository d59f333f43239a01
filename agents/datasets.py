"""The teachers' datasets: Minari datasets of every oracle on every robot, as D4RL and
Minari publish them (expert, medium, random), for imitation and offline RL.

    lm-envs collect --all                       # the whole set (DATASET_SET)
    lm-envs collect --env LMRobot-R3-v0 --method dynamic --quality expert

Dataset ids: ``lm_envs/<robot>[-Obstacles]/<method>-<quality>-v0`` (e.g.
``lm_envs/R3/dynamic-expert-v0``, ``lm_envs/R2-Obstacles/geometric-medium-v0``) and
``lm_envs/<robot>[-Obstacles]/random-<control>-v0``.

* **expert**: the oracle's own actions.
* **medium**: the oracle with each action replaced by a uniformly random one with
  probability ``epsilon`` and Gaussian noise of std ``sigma`` on the rest (clipped to
  the action box), recorded as executed.
* **random**: uniform random actions.

The env is ``gym.make(env_id, control=<the oracle's control>, max_episode_steps=...)``,
so ``dataset.recover_environment()`` rebuilds it with its kwargs. Episode k of a
dataset is ``reset(seed=seed0 + k)`` with ``seed0`` in task sets 10-12
(``COLLECTION_SEED0``), never one of the evaluation task sets (0-9). Every dataset's
metadata holds ``lm_envs``: the oracle method, quality and noise, the env id and
kwargs, the seeds, the lm_envs version and commit.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from lm_envs.extras import require
from lm_envs.observation import has_obstacles, robot_name

QUALITIES = ("expert", "medium", "random")
# first task seed of each quality: task sets 10, 11, 12 (evaluation uses task sets 0-9)
COLLECTION_SEED0 = {"expert": 1_000_000, "medium": 1_100_000, "random": 1_200_000}
MEDIUM_EPSILON = 0.2        # probability that a medium action is uniformly random ...
MEDIUM_SIGMA = 0.2          # ... and the std of the Gaussian noise on the others (action units)
OBSTACLE_EPISODE_STEPS = {"R1": 1500, "R2": 1500, "R3": 2000}   # the obstacle ids' evaluation limits


def dataset_family(env_id: str) -> str:
    """The dataset family of an env id: its robot, with ``-Obstacles`` for the obstacle ids."""
    env = env_id.split(":")[-1]
    return robot_name(env) + ("-Obstacles" if has_obstacles(env) else "")


def dataset_id(env_id: str, name: str) -> str:
    """``lm_envs/<family>/<name>-v0``: the Minari id of the dataset ``name`` (e.g.
    ``"feedback-expert"``) of an env id's family."""
    return f"lm_envs/{dataset_family(env_id)}/{name}-v0"


def dataset_control(name: str) -> str:
    """The control a dataset named ``<method>-<quality>`` or ``random-<control>`` acts in."""
    from baselines import ORACLE_CONTROL, ORACLE_METHODS

    method, _, rest = name.partition("-")
    if method == "random" and rest in ("mode", "torque"):
        return rest
    if method not in ORACLE_METHODS or rest not in QUALITIES[:2]:
        raise ValueError(f"dataset {name!r} is not valid: <method>-<quality> with a method of "
                         f"{list(ORACLE_METHODS)} and a quality of {list(QUALITIES[:2])}, or random-mode / random-torque")
    return ORACLE_CONTROL.get(method, "mode")


@dataclass(frozen=True)
class DatasetSpec:
    """One dataset of the set: an env id, the policy (an oracle method or "random"),
    the quality, the control (``None``: the oracle's own) and the size."""

    env_id: str
    method: str = "feedback"
    quality: str = "expert"
    control: str | None = None
    episodes: int = 200
    max_episode_steps: int | None = None
    epsilon: float = MEDIUM_EPSILON
    sigma: float = MEDIUM_SIGMA

    def __post_init__(self) -> None:
        from baselines import ORACLE_CONTROL, ORACLE_METHODS

        if self.quality not in QUALITIES:
            raise ValueError(f"quality={self.quality!r} is not valid; choose one of {list(QUALITIES)}")
        if self.quality == "random":
            object.__setattr__(self, "method", "random")
        elif self.method not in ORACLE_METHODS:
            raise ValueError(f"method={self.method!r} is not valid; choose one of {list(ORACLE_METHODS)}")
        own = ORACLE_CONTROL.get(self.method, "mode")
        control = self.control or own
        if control not in ("mode", "torque") or (self.method != "random" and control != own):
            raise ValueError(f"control={self.control!r}: the {self.method} oracle acts in {own} control")
        object.__setattr__(self, "control", control)
        if self.episodes < 1 or not 0.0 <= self.epsilon <= 1.0 or self.sigma < 0.0:
            raise ValueError("episodes must be >= 1, epsilon in [0, 1] and sigma >= 0")

    @property
    def name(self) -> str:
        """The dataset's name within its family: ``<method>-<quality>`` or ``random-<control>``."""
        return f"random-{self.control}" if self.quality == "random" else f"{self.method}-{self.quality}"

    @property
    def dataset_id(self) -> str:
        return dataset_id(self.env_id, self.name)

    @property
    def seed0(self) -> int:
        return COLLECTION_SEED0[self.quality]

    def env_kwargs(self) -> dict[str, Any]:
        kwargs: dict[str, Any] = {"control": self.control}
        if self.max_episode_steps:
            kwargs["max_episode_steps"] = self.max_episode_steps
        return kwargs


def dataset_set(episodes: int = 200, max_episode_steps: int | None = None) -> list[DatasetSpec]:
    """The whole set: on each robot the feedback (mode control) and dynamic (torque
    control) oracles, on each obstacle id the geometric oracle, each expert and medium,
    and random data of every env and control they use (``max_episode_steps``: one
    limit for all, default :func:`collection_limit`)."""
    import lm_envs
    out = []
    for env_id in lm_envs.ENV_IDS:
        n = max_episode_steps or collection_limit(env_id)
        for method in ("feedback", "dynamic"):
            out += [DatasetSpec(env_id, method, q, episodes=episodes, max_episode_steps=n) for q in ("expert", "medium")]
        out += [DatasetSpec(env_id, quality="random", control=c, episodes=episodes, max_episode_steps=n)
                for c in ("mode", "torque")]
    for env_id in lm_envs.OBSTACLE_ENV_IDS:
        n = max_episode_steps or collection_limit(env_id)
        out += [DatasetSpec(env_id, "geometric", q, episodes=episodes, max_episode_steps=n) for q in ("expert", "medium")]
        out.append(DatasetSpec(env_id, quality="random", control="mode", episodes=episodes, max_episode_steps=n))
    return out


class _Actor:
    """The policy of a spec: the oracle, the noisy oracle, or uniform random actions."""

    def __init__(self, spec: DatasetSpec, env: gym.Env):
        from baselines import make_oracle

        self.spec, self.space = spec, env.action_space
        self.oracle = None if spec.quality == "random" else make_oracle(env, spec.method)
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        if self.oracle is not None:
            self.oracle.reset()

    def act(self, obs: Any, start: bool) -> np.ndarray:
        low, high = self.space.low, self.space.high
        if self.oracle is None:
            return self.rng.uniform(low, high).astype(np.float32)
        a = np.asarray(self.oracle.predict(obs, episode_start=np.array([start]))[0], dtype=np.float32)
        if self.spec.quality == "medium":
            if self.rng.random() < self.spec.epsilon:
                a = self.rng.uniform(low, high)
            else:
                a = a + self.rng.normal(0.0, self.spec.sigma, a.shape)
            a = np.clip(a, low, high).astype(np.float32)
        return a


def collection_limit(env_id: str) -> int:
    """The episode limit of the datasets of an env id: the RL limit (400 / 400 / 800
    steps: the oracles' p95 times fit well inside), on the obstacle ids the evaluation's
    1500 / 1500 / 2000."""
    from agents.config import episode_limit

    if has_obstacles(env_id):
        return OBSTACLE_EPISODE_STEPS[robot_name(env_id)]
    return episode_limit(env_id)


def record(spec: DatasetSpec, overwrite: bool = True, log: Callable[[str], None] | None = print,
           dataset_id: str | None = None, seed0: int | None = None) -> Any:
    """Record the dataset of ``spec`` with Minari; returns it. ``dataset_id`` and
    ``seed0`` override the spec's (the older demonstration ids of agents.demos)."""
    minari = require("minari", "demos", "recording datasets")
    from agents.policies import provenance

    dataset_id = dataset_id or spec.dataset_id
    seed0 = spec.seed0 if seed0 is None else seed0
    if overwrite and dataset_id in minari.list_local_datasets():
        minari.delete_dataset(dataset_id)
    env = minari.DataCollector(gym.make(spec.env_id, **spec.env_kwargs()), record_infos=False)
    actor = _Actor(spec, env.unwrapped)
    for k in range(spec.episodes):
        obs, _ = env.reset(seed=seed0 + k)
        actor.reset(seed0 + k)
        start = True
        while True:
            obs, _, term, trunc, _ = env.step(actor.act(obs, start))
            start = False
            if term or trunc:
                break
        if log and ((k + 1) % 50 == 0 or k + 1 == spec.episodes):
            log(f"  {dataset_id}: {k + 1}/{spec.episodes} episodes")
    noise = f", epsilon {spec.epsilon}, sigma {spec.sigma}" if spec.quality == "medium" else ""
    dataset = env.create_dataset(
        dataset_id=dataset_id, algorithm_name=f"lm_envs {spec.method} ({spec.quality}{noise})",
        author="lm_envs", author_email="lm_envs@example.org", code_permalink="https://example.org/lm_envs",
        eval_env=env.spec,
        description=f"{spec.episodes} episodes of the {spec.method} policy ({spec.quality}) on {spec.env_id} "
                    f"in {spec.control} control, reset seeds {seed0}..{seed0 + spec.episodes - 1}")
    env.close()
    meta = {**dataclasses.asdict(spec), "env_kwargs": spec.env_kwargs(), "seed0": seed0,
            "seeds": [seed0, seed0 + spec.episodes - 1], **provenance()}
    dataset.storage.update_metadata({"lm_envs": meta})
    return dataset


def dataset_info(dataset: Any) -> dict[str, Any]:
    """The ``lm_envs`` metadata of a dataset of this module."""
    info = dataset.storage.metadata.get("lm_envs")
    if not isinstance(info, dict):
        raise ValueError(f"{dataset.spec.dataset_id} has no lm_envs metadata (not recorded by agents.datasets)")
    return info


def transitions(dataset: Any) -> dict[str, np.ndarray]:
    """The dataset's steps as aligned transition arrays: row t of episode k holds its
    observation, the action taken there, the reward, the next observation and whether
    the step ended the episode by termination or by the time limit. Each episode
    contributes its N actions and the N + 1 observations around them (an episode's
    last observation is a ``next_observation`` only); no row mixes two episodes, which
    a plain concatenation of N + 1 observations with N actions would (d3rlpy 2.8's
    ``get_minari`` shifts episode k by k steps so)."""
    obs, act, rew, nxt, term, trunc = [], [], [], [], [], []
    for ep in dataset.iterate_episodes():
        o = np.asarray(ep.observations)
        n = len(ep.actions)
        if len(o) != n + 1:
            raise ValueError(f"episode {ep.id} has {len(o)} observations for {n} actions (N + 1 expected)")
        obs.append(o[:-1])
        nxt.append(o[1:])
        act.append(np.asarray(ep.actions))
        rew.append(np.asarray(ep.rewards, dtype=np.float64))
        term.append(np.asarray(ep.terminations, dtype=bool))
        trunc.append(np.asarray(ep.truncations, dtype=bool))
    cat = np.concatenate
    return {"observations": cat(obs), "actions": cat(act), "rewards": cat(rew), "next_observations": cat(nxt),
            "terminals": cat(term), "timeouts": cat(trunc)}


def to_d3rlpy(dataset: Any) -> Any:
    """The dataset as a d3rlpy ``MDPDataset`` (the ``offline`` extra), built from
    :func:`transitions`: every episode ends on its own last step (terminal or timeout),
    so d3rlpy's episodes are the recorded ones."""
    d3rlpy = require("d3rlpy", "offline", "offline RL datasets")
    t = transitions(dataset)
    timeouts = t["timeouts"] & ~t["terminals"]
    return d3rlpy.dataset.MDPDataset(observations=t["observations"], actions=t["actions"],
                                     rewards=t["rewards"], terminals=t["terminals"].astype(np.float32),
                                     timeouts=timeouts.astype(np.float32))
