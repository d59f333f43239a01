"""Training as a function: :class:`TrainConfig` in, a run directory out. PPO (the
default, or :class:`agents.guidance.GuidedPPO` with oracle guidance) and the
off-policy SAC and TD3 (``algo``), each from its rl-zoo file in agents/hyperparams/.

Run layout (one directory per run)::

    <out>/<env>/<tag>/seed<k>/
        model.zip  vecnormalize.pkl      final (or interrupted) model and its normalisation
        agent.json                       the agent format of agents.policies (algo, env,
                                         env_wrapper, episode limit, provenance)
        hyperparams.json                 the PPO arguments and run options it trained with
        best/best_model.zip              best by the eval callback's mean reward
        checkpoints/                     model_<steps>_steps.zip (+ vecnormalize)
        eval/evaluations.npz             EvalCallback log: timesteps, results, successes
        progress.csv  events.*           CSV and TensorBoard logs

Hyperparameters come from the rl-zoo file (``agents/hyperparams/ppo.yml``), so
``rl_zoo3.train`` trains the same agent. Evaluation during training runs on a
separate env seeded 10_000 + seed and reports the success rate. ``resume``
continues a run in its directory with its saved options. An interrupt
(KeyboardInterrupt; :func:`train` turns SIGTERM into one) saves a usable model first.
"""
from __future__ import annotations

import csv
import inspect
import json
import os
import shutil
import signal
import threading
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from lm_envs.extras import require

require("stable_baselines3", "train", "agents.train")

from stable_baselines3 import PPO, SAC, TD3  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.logger import CSVOutputFormat, configure  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

from agents.callbacks import BestSuccess, CriticWarmup, GoalCurriculum  # noqa: E402
from agents.guidance import GuidanceConfig, GuidedPPO, OracleLabeller  # noqa: E402
from agents.vec import make_train_env  # noqa: E402
from agents.config import (ALGORITHMS, callbacks_from, default_conf_file, episode_limit,  # noqa: E402
                           load_hyperparams, wrapper_fn)
from agents.netformat import flat_actor, flat_rms  # noqa: E402
from agents.policies import (AGENT_FILE, OBS_RMS_FILE, POLICY_FILE, load_obs_rms, read_agent_json,  # noqa: E402
                             write_agent_json)

# the run options that hyperparams.json records and resume restores
ALGORITHM_CLASSES = {"ppo": PPO, "sac": SAC, "td3": TD3}
RUN_OPTIONS = ("bc_warmstart", "warmstart_std", "no_curriculum", "critic_warmup", "env_backend", "guidance", "keep_best")
_NOT_OVERRIDABLE = {"self", "policy", "env", "device", "seed", "verbose", "_init_setup_model"}
ENV_BACKENDS = ("native", "dummy")


@dataclass
class TrainConfig:
    """One training run.

    Args:
        env_id: the task, e.g. ``"LMRobot-R3-v0"``.
        algo: ``"ppo"`` (default), ``"sac"`` or ``"td3"`` (stable-baselines3); the conf
            file defaults to agents/hyperparams/<algo>.yml and the tag to ``algo``.
        env_kwargs: keyword arguments of ``gym.make`` (e.g. ``{"control": "torque"}``);
            recorded in agent.json, so that evaluation rebuilds the same env. The
            conf file's entry is chosen by ``control`` (agents.config.hyperparams_key).
        seed: training seed (also names the run directory ``seed<k>``).
        timesteps: env steps to train (None: ``n_timesteps`` of the conf file);
            with ``resume``, the steps to add.
        n_envs: parallel envs (None: ``n_envs`` of the conf file).
        out: root of the run layout.
        tag: algo directory name, e.g. ``ppo`` or ``ppo_bc`` (None: ``algo``).
        conf_file: the rl-zoo hyperparameter file (None: the algorithm's shipped one).
        overrides: the algorithm's keyword arguments replacing the conf file's
            (rl_zoo3's ``--hyperparams``); unknown names raise ValueError listing the
            valid ones.
        resume: continue the run in its directory (its saved options are restored).
        bc_warmstart: a saved BC agent (directory) whose weights start the policy.
        warmstart_std: raise a clone's action std to at least this (0: keep it). BC
            fits a narrow Gaussian (an R3 clone: 0.12) whose log-probabilities PPO's
            first updates move by nats.
        critic_warmup: with ``bc_warmstart``: env steps during which only the value
            function learns (:class:`agents.callbacks.CriticWarmup`).
        no_curriculum: drop GoalCurriculum from the conf file's callbacks.
        max_episode_steps: RL episode limit (None: ``agents.config.RL_EPISODE_STEPS``).
        eval_freq, eval_episodes: evaluation during training (env steps, episodes).
        checkpoint_freq: env steps between checkpoints.
        progress_bar: show SB3's progress bar.
        env_backend: ``"native"`` (default): the batched env of ``gym.make_vec`` with
            the batched agent wrappers (:func:`agents.vec.make_train_env`, the same
            episodes as ``"dummy"``, ~2-3x the env throughput); ``"dummy"``: SB3's
            ``DummyVecEnv`` over ``gym.make`` envs (any env_wrapper).
        env_threads: with ``"native"``: 1 or 2 threads stepping the batch's physics.
        guidance: oracle guidance (:class:`agents.guidance.GuidanceConfig`, or its
            fields as a dict): the run trains :class:`agents.guidance.GuidedPPO`, PPO
            plus a loss toward the oracle's labels of the mean action's states.
        keep_best: the run's saved agent is the policy of its evaluation with the
            highest success (the later of equals; kept in ``best_success/``), not its
            last; ``model.zip`` stays the last state, which ``resume`` continues. The
            evaluation env's tasks are its own, so this is early stopping on held-out
            tasks (a fine-tuned clone in torque control peaked and then fell).
    """

    env_id: str = "LMRobot-R1-v0"
    algo: str = "ppo"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    timesteps: int | None = None
    n_envs: int | None = None
    out: str = "runs"
    tag: str | None = None
    conf_file: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    resume: bool = False
    bc_warmstart: str | None = None
    warmstart_std: float = 0.0
    critic_warmup: int = 50_000
    no_curriculum: bool = False
    max_episode_steps: int | None = None
    eval_freq: int = 20_000
    eval_episodes: int = 20
    checkpoint_freq: int = 100_000
    progress_bar: bool = True
    env_backend: str = "native"
    env_threads: int = 1
    guidance: GuidanceConfig | None = None
    keep_best: bool = False

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ValueError(f"TrainConfig.algo={self.algo!r} is not valid; choose one of {list(ALGORITHMS)}")
        self.tag = self.tag or self.algo
        self.conf_file = self.conf_file or default_conf_file(self.algo)
        if isinstance(self.guidance, dict):
            self.guidance = GuidanceConfig.from_dict(self.guidance)
        elif self.guidance is not None and not isinstance(self.guidance, GuidanceConfig):
            raise ValueError(f"TrainConfig.guidance must be a GuidanceConfig, its fields as a dict, or None; "
                             f"got {self.guidance!r}")

    @property
    def control(self) -> str:
        return self.env_kwargs.get("control", "mode")

    @property
    def obs_format(self) -> str:
        return self.env_kwargs.get("obs_format", "flat")

    @property
    def run_dir(self) -> str:
        return os.path.join(self.out, self.env_id.split(":")[-1], self.tag, f"seed{self.seed}")

    def check(self) -> None:
        """Raise ValueError on bad options, before anything is written."""
        for name in ("timesteps", "n_envs", "max_episode_steps"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int) and v > 0):
                raise ValueError(f"TrainConfig.{name} must be a positive int or None, got {v!r}")
        if self.env_backend not in ENV_BACKENDS:
            raise ValueError(f"TrainConfig.env_backend={self.env_backend!r} is not valid; choose one of "
                             f"{list(ENV_BACKENDS)}")
        if self.env_threads not in (1, 2):
            raise ValueError(f"TrainConfig.env_threads must be 1 or 2, got {self.env_threads!r}")
        for name in ("eval_freq", "eval_episodes", "checkpoint_freq", "critic_warmup"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 0):
                raise ValueError(f"TrainConfig.{name} must be an int >= 0, got {v!r}")
        if self.warmstart_std < 0:
            raise ValueError(f"TrainConfig.warmstart_std must be >= 0, got {self.warmstart_std}")
        if self.resume and self.overrides:
            raise ValueError("overrides apply to new runs; a resumed run keeps the hyperparameters saved in its "
                             "model.zip")
        cls = ALGORITHM_CLASSES[self.algo]
        valid = set(inspect.signature(cls.__init__).parameters) - _NOT_OVERRIDABLE
        unknown = sorted(set(self.overrides) - valid)
        if unknown:
            raise ValueError(f"overrides {unknown} are not {cls.__name__} arguments; valid: {sorted(valid)}")
        if self.algo == "ppo":
            check_ppo_values(self.overrides)
        elif self.guidance is not None or self.bc_warmstart:
            raise ValueError(f"guidance and bc_warmstart train PPO; algo={self.algo!r} takes neither")
        if self.resume and not os.path.isfile(os.path.join(self.run_dir, "model.zip")):
            raise ValueError(f"resume: no {os.path.join(self.run_dir, 'model.zip')}")
        if self.bc_warmstart and not os.path.isdir(self.bc_warmstart):
            raise ValueError(f"bc_warmstart={self.bc_warmstart!r} is not a saved agent directory")
        if "max_episode_steps" in self.env_kwargs:
            raise ValueError("give the episode limit as TrainConfig.max_episode_steps, not in env_kwargs")
        gym.make(self.env_id, **self.env_kwargs).close()      # unknown or bad env kwargs raise here
        if self.obs_format == "goal" and self.algo == "ppo":
            raise ValueError("obs_format='goal' trains SAC or TD3 (with HER: the goal/<id> entries of "
                             "agents/hyperparams/sac.yml, td3.yml); PPO trains on flat observations")
        load_hyperparams(self.env_id, self.conf_file, self.control, self.obs_format)


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """rl_zoo3-style ``KEY:VALUE`` items (values parsed as YAML) as a dict."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"expected KEY:VALUE items, got {item!r}")
        parsed = yaml.safe_load(value)
        if isinstance(parsed, str):      # YAML 1.1 reads 3e-5 (no dot) as a string
            try:
                parsed = float(parsed)
            except ValueError:
                pass
        out[key] = parsed
    return out


@dataclass
class TrainResult:
    run_dir: str
    model: Any
    timesteps: int          # steps trained in this call
    wall_time: float        # [s]
    interrupted: bool


class ContinuedCSV(CSVOutputFormat):
    """SB3's CSV log, continuing an existing progress.csv (on resume) instead of
    truncating it (SB3 opens it with ``w+``)."""

    def __init__(self, filename: str):
        old = ""
        if os.path.exists(filename):
            with open(filename) as fh:
                old = fh.read()
        super().__init__(filename)
        if old.strip():
            self.file.write(old if old.endswith("\n") else old + "\n")
            self.file.flush()
            self.keys = next(csv.reader([old.splitlines()[0]]))


def warm_start(policy: Any, clone_dir: str, env_wrapper: list, std: float) -> None:
    """Load a saved clone's weights into ``policy``, its action std raised to >= ``std``."""
    import torch

    from agents.policies import load_policy

    clone_wrapper = read_agent_json(clone_dir).get("env_wrapper") or []
    if clone_wrapper != (env_wrapper or []):
        raise ValueError(f"bc_warmstart: {clone_dir} acts through env_wrapper {clone_wrapper}, this run through "
                         f"{env_wrapper}; clone with the same conf file")
    weights = load_policy(clone_dir).policy.state_dict()
    policy.load_state_dict(weights, strict=False)
    if std > 0:
        with torch.no_grad():
            policy.log_std.clamp_(min=float(np.log(std)))


# ranges of PPO's numeric arguments: (low, high, low inclusive); ints must be ints
_PPO_RANGES = {"learning_rate": (0.0, None, False), "gamma": (0.0, 1.0, False), "gae_lambda": (0.0, 1.0, True),
               "clip_range": (0.0, None, False), "ent_coef": (0.0, None, True), "vf_coef": (0.0, None, True),
               "max_grad_norm": (0.0, None, False), "target_kl": (0.0, None, False)}
_PPO_INTS = ("n_steps", "batch_size", "n_epochs")


def check_ppo_values(values: dict) -> None:
    """PPO keyword arguments with numbers in their valid ranges (ValueError naming the key)."""
    for key, v in values.items():
        if key in _PPO_INTS and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise ValueError(f"PPO argument {key} must be an int >= 1, got {v!r}")
        if key in _PPO_RANGES and v is not None:
            lo, hi, closed = _PPO_RANGES[key]
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and \
                (v >= lo if closed else v > lo) and (hi is None or v <= hi)
            if not ok:
                raise ValueError(f"PPO argument {key} must be a number {'>=' if closed else '>'} {lo}"
                                 f"{f' and <= {hi}' if hi is not None else ''}, got {v!r}")


def _write_safe_agent(run_dir: str, model: Any, env: Any, cfg: TrainConfig, hp: dict, limit: int,
                      **extra: Any) -> None:
    """The run as a saved agent beside its pickles (agents.policies): the policy's
    architecture and steps in agent.json, policy.safetensors, obs_rms.npz; so the run
    loads without unpickling anything."""
    from agents.policies import write_policy_files

    net = model.policy if cfg.algo == "ppo" else model.actor        # what acts: the actor of SAC / TD3
    rms = env.obs_rms if isinstance(env, VecNormalize) else None
    if isinstance(net.observation_space, gym.spaces.Dict):         # HER: the same actor on FlattenGoal's vector
        space = net.observation_space
        net, keys = flat_actor(net)
        rms = flat_rms(rms or {}, space, keys)
    config = write_policy_files(run_dir, net, rms if rms is not None else _identity_rms(net.observation_space.shape))
    write_agent_json(run_dir, cfg.algo, cfg.env_id, saved_wrapper(hp, cfg), limit, env_kwargs=cfg.env_kwargs,
                     policy=config, timesteps=int(model.num_timesteps), **extra)


BEST_DIR = "best_success"      # keep_best: the saved agent of the run's best evaluation


def _best_success(cfg: TrainConfig, hp: dict, limit: int) -> BestSuccess:
    """keep_best's callback: the policy of each new best evaluation as a saved agent in
    ``<run>/best_success/`` (its agent.json's ``selected``: steps and success rate)."""
    best_dir = os.path.join(cfg.run_dir, BEST_DIR)
    best = -1.0
    if cfg.resume and os.path.isfile(os.path.join(best_dir, AGENT_FILE)):
        with open(os.path.join(best_dir, AGENT_FILE)) as fh:
            best = float(json.load(fh)["selected"]["eval_success"])

    def save(model: Any, timesteps: int, success: float) -> None:
        _write_safe_agent(best_dir, model, model.get_env(), cfg, hp, limit,
                          selected={"timesteps": timesteps, "eval_success": success,
                                    "eval_episodes": cfg.eval_episodes})
    return BestSuccess(save, best)


def _use_best(run_dir: str) -> None:
    """Make the run's saved agent the one in ``best_success/`` (if an evaluation ran)."""
    best_dir = os.path.join(run_dir, BEST_DIR)
    if os.path.isfile(os.path.join(best_dir, AGENT_FILE)):
        for name in (AGENT_FILE, POLICY_FILE, OBS_RMS_FILE):
            shutil.copy(os.path.join(best_dir, name), os.path.join(run_dir, name))


def saved_wrapper(hp: dict, cfg: TrainConfig) -> list:
    """The env_wrapper a run's saved agent acts through: the conf file's, and for the
    goal format FlattenGoal last (the saved actor reads the flattened Dict)."""
    return list(hp["env_wrapper"]) + (["agents.wrappers.FlattenGoal"] if cfg.obs_format == "goal" else [])


def _identity_rms(shape: tuple) -> Any:
    """Statistics that leave observations as they are (a run without VecNormalize)."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    rms = RunningMeanStd(shape=shape)
    rms.mean, rms.var, rms.count = np.zeros(shape), np.ones(shape) - 1e-8, 1.0
    return rms


def _algo_kwargs(hp: dict, env: Any) -> dict:
    """The conf file's keyword arguments, with its rl-zoo noise keys as an action noise."""
    kwargs = dict(hp["kwargs"])
    if hp.get("noise") is not None:
        n = int(np.prod(env.action_space.shape))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), hp["noise"][1] * np.ones(n))
    return kwargs


def _option_value(v: Any) -> Any:
    return v.as_dict() if isinstance(v, GuidanceConfig) else v


def _restore_options(cfg: TrainConfig) -> TrainConfig:
    saved = os.path.join(cfg.run_dir, "hyperparams.json")
    if not os.path.exists(saved):
        return cfg
    with open(saved) as fh:
        saved = json.load(fh)
    if saved.get("algo", "ppo") != cfg.algo:
        raise ValueError(f"resume: {cfg.run_dir} is a {saved.get('algo', 'ppo')} run; resume it with "
                         f"algo={saved.get('algo', 'ppo')!r}")
    # the saved run's options, except where this call asks for something else than the default
    # (e.g. resuming with no_curriculum=True to finish on the default tasks)
    defaults = TrainConfig()
    values = {k: saved[k] for k in RUN_OPTIONS
              if k in saved and saved[k] is not None and getattr(cfg, k) == getattr(defaults, k)}
    return TrainConfig(**{**asdict(cfg), **values})


def _make_envs(cfg: TrainConfig, hp: dict, limit: int) -> tuple[Any, Any]:
    # native: one batched env (agents.vec); dummy: DummyVecEnv (subprocesses cost more than they
    # save: a single env steps in ~0.3 ms). Evaluation runs on one DummyVecEnv env either way.
    # The episode limit goes to gym.make, inside Monitor (see agents/hyperparams/ppo.yml).
    env_kwargs = {**cfg.env_kwargs, "max_episode_steps": limit}
    wrap = wrapper_fn(hp["env_wrapper"]) if hp["env_wrapper"] else None
    n_envs = cfg.n_envs or hp["n_envs"]
    # the native batch holds flat observations: the goal format (HER) steps DummyVecEnv
    if cfg.env_backend == "native" and cfg.obs_format == "flat":   # (VecNormalize's sync needs both wrapped alike)
        env, eval_env = (make_train_env(cfg.env_id, n, seed, hp, env_kwargs=cfg.env_kwargs, max_episode_steps=limit,
                                        normalize=False, threads=threads)
                         for n, seed, threads in ((n_envs, cfg.seed, cfg.env_threads), (1, 10_000 + cfg.seed, 1)))
    else:
        env, eval_env = (make_vec_env(cfg.env_id, n_envs=n, seed=seed, vec_env_cls=DummyVecEnv, env_kwargs=env_kwargs,
                                      wrapper_class=wrap) for n, seed in ((n_envs, cfg.seed), (1, 10_000 + cfg.seed)))
    if hp["normalize"]:
        vecnorm = os.path.join(cfg.run_dir, "vecnormalize.pkl")
        if cfg.resume and os.path.exists(vecnorm):
            env = VecNormalize.load(vecnorm, env)
        else:
            env = VecNormalize(env, gamma=hp["kwargs"].get("gamma", 0.99))
            if cfg.bc_warmstart:
                env.obs_rms = load_obs_rms(cfg.bc_warmstart, frozen=True)  # the clone's inputs, kept fixed
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False)   # synced by EvalCallback
    return env, eval_env


def _callbacks(cfg: TrainConfig, hp: dict, eval_env: Any, n_envs: int, limit: int, extra: list) -> list:
    run_dir = cfg.run_dir
    evaluator = EvalCallback(eval_env, n_eval_episodes=cfg.eval_episodes, eval_freq=max(1, cfg.eval_freq // n_envs),
                             log_path=os.path.join(run_dir, "eval"), best_model_save_path=os.path.join(run_dir, "best"),
                             deterministic=True, verbose=0,
                             callback_after_eval=_best_success(cfg, hp, limit) if cfg.keep_best else None)
    log = os.path.join(run_dir, "eval", "evaluations.npz")
    if cfg.resume and os.path.exists(log):      # continue the learning curve
        old = np.load(log)
        evaluator.evaluations_timesteps = list(old["timesteps"])
        evaluator.evaluations_results = [list(r) for r in old["results"]]
        evaluator.evaluations_length = [list(r) for r in old["ep_lengths"]]
        if "successes" in old:
            evaluator.evaluations_successes = [list(r) for r in old["successes"]]
        evaluator.best_mean_reward = float(np.max(np.mean(old["results"], axis=1)))
    out = [evaluator, CheckpointCallback(save_freq=max(1, cfg.checkpoint_freq // n_envs),
                                         save_path=os.path.join(run_dir, "checkpoints"), name_prefix="model",
                                         save_vecnormalize=True)]
    zoo = callbacks_from(hp["callback"])
    if cfg.no_curriculum:
        zoo = [cb for cb in zoo if not isinstance(cb, GoalCurriculum)]
    if cfg.resume:
        saved = saved_curriculum(run_dir)
        for cb in zoo:
            if isinstance(cb, GoalCurriculum) and saved is not None:
                cb.restore(saved)
    out += zoo
    if cfg.bc_warmstart and cfg.critic_warmup > 0:
        out.append(CriticWarmup(cfg.critic_warmup))
    return out + list(extra)


def _model(cfg: TrainConfig, hp: dict, env: Any, limit: int, model_path: str) -> Any:
    """The run's model (new, from a clone, or loaded to resume), guided if asked, logging
    into the run directory (progress.csv continued on resume)."""
    algo = GuidedPPO if cfg.guidance is not None else ALGORITHM_CLASSES[cfg.algo]
    if cfg.resume:
        model = algo.load(model_path, env=env, device="cpu")
    else:
        model = algo(hp["policy"], env, seed=cfg.seed, device="cpu", verbose=0, **_algo_kwargs(hp, env))
        if cfg.bc_warmstart:
            warm_start(model.policy, cfg.bc_warmstart, hp["env_wrapper"], cfg.warmstart_std)
    if cfg.guidance is not None:
        model.guidance = cfg.guidance
        model.labeller = OracleLabeller(cfg.env_id, hp["env_wrapper"], cfg.env_kwargs, limit, cfg.guidance.oracle)
    logger = configure(cfg.run_dir, ["tensorboard"])
    csv_path = os.path.join(cfg.run_dir, "progress.csv")
    logger.output_formats.append(ContinuedCSV(csv_path) if cfg.resume else CSVOutputFormat(csv_path))
    model.set_logger(logger)
    return model


CURRICULUM_FILE = "curriculum.json"


def saved_curriculum(run_dir: str) -> dict | None:
    """The goal curriculum's level saved with a run: ``curriculum.json``, or for runs
    saved before that file existed the last ``curriculum/goal_max`` in progress.csv."""
    path = os.path.join(run_dir, CURRICULUM_FILE)
    if os.path.exists(path):
        with open(path) as fh:
            return json.load(fh)
    csv_path = os.path.join(run_dir, "progress.csv")
    if not os.path.exists(csv_path):
        return None
    with open(csv_path, newline="") as fh:
        levels = [row.get("curriculum/goal_max") for row in csv.DictReader(fh)]
    levels = [float(v) for v in levels if v not in (None, "")]
    return {"goal_max": levels[-1]} if levels else None


def _save_curriculum(run_dir: str, callbacks: list) -> None:
    for cb in callbacks:
        if isinstance(cb, GoalCurriculum):
            with open(os.path.join(run_dir, CURRICULUM_FILE), "w") as fh:
                json.dump(cb.state(), fh)


def train(cfg: TrainConfig, callbacks: list[BaseCallback] | None = None) -> TrainResult:
    """Train (or, with ``cfg.resume``, continue) one run; see the module docstring.

    ``callbacks`` are added to the run's own (evaluation, checkpoints, the conf
    file's callbacks): e.g. a sweep's reporting callback."""
    import torch

    cfg.check()
    if cfg.resume:
        cfg = _restore_options(cfg)
    torch.set_num_threads(1)   # PPO with small MLPs: one thread per process is fastest
    hp = load_hyperparams(cfg.env_id, cfg.conf_file, cfg.control, cfg.obs_format)
    hp["kwargs"].update(cfg.overrides)
    n_envs = cfg.n_envs or hp["n_envs"]
    timesteps = cfg.timesteps or hp["n_timesteps"]
    limit = cfg.max_episode_steps or episode_limit(cfg.env_id)
    run_dir = cfg.run_dir
    os.makedirs(run_dir, exist_ok=True)
    write_agent_json(run_dir, cfg.algo, cfg.env_id, saved_wrapper(hp, cfg), limit, env_kwargs=cfg.env_kwargs)
    if not cfg.resume:
        with open(os.path.join(run_dir, "hyperparams.json"), "w") as fh:
            json.dump({cfg.algo: hp["kwargs"], "algo": cfg.algo, "n_envs": n_envs, "conf_file": cfg.conf_file,
                       "overrides": cfg.overrides, "env_kwargs": cfg.env_kwargs,
                       **{k: _option_value(getattr(cfg, k)) for k in RUN_OPTIONS}}, fh, indent=1, default=str)
    env, eval_env = _make_envs(cfg, hp, limit)
    model_path = os.path.join(run_dir, "model.zip")
    model = _model(cfg, hp, env, limit, model_path)
    print(f"run {run_dir}: {timesteps:,} steps, {n_envs} envs, {cfg.algo} hyperparameters {hp['kwargs']}", flush=True)
    start_steps, t0, interrupted = model.num_timesteps, time.time(), False
    _STOP.clear()
    previous = ({sig: signal.signal(sig, _interrupt) for sig in (signal.SIGTERM, signal.SIGINT)}
                if _main_thread() else {})
    run_callbacks = _callbacks(cfg, hp, eval_env, n_envs, limit, callbacks or [])
    try:
        model.learn(total_timesteps=timesteps, callback=run_callbacks + [_StopOnSignal()],
                    progress_bar=cfg.progress_bar, reset_num_timesteps=not cfg.resume)
    except KeyboardInterrupt:
        interrupted = True
        print("interrupted: saving a usable checkpoint", flush=True)
    finally:
        model.save(model_path)
        _save_curriculum(run_dir, run_callbacks)
        if isinstance(env, VecNormalize):
            env.save(os.path.join(run_dir, "vecnormalize.pkl"))
        _write_safe_agent(run_dir, model, env, cfg, hp, limit)
        if cfg.keep_best:
            _use_best(run_dir)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    wall = time.time() - t0
    done = model.num_timesteps - start_steps
    print(f"saved {model_path} at {model.num_timesteps:,} steps; wall time {wall:.0f} s "
          f"({done / max(wall, 1e-9):,.0f} steps/s)", flush=True)
    return TrainResult(run_dir, model, done, wall, interrupted)


_STOP = threading.Event()     # set by SIGTERM / SIGINT during train()


def _interrupt(signum, frame):
    """Raise KeyboardInterrupt where the signal lands, and remember it: landing inside
    a C callback (Pymunk's collision callbacks run through cffi) the exception is
    printed and dropped, so _StopOnSignal raises it again at the next env step."""
    _STOP.set()
    raise KeyboardInterrupt


class _StopOnSignal(BaseCallback):
    """Raises KeyboardInterrupt at the first env step after a signal whose own
    KeyboardInterrupt was swallowed (:func:`_interrupt`)."""

    def _on_step(self) -> bool:
        if _STOP.is_set():
            raise KeyboardInterrupt
        return True


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()
