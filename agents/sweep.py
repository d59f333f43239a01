"""Benchmark sweeps on Ray Tune: robots × algorithms × seeds × task variants, then one
evaluation of everything next to the oracles and one aggregated report.

A sweep file (YAML)::

    name: smoke                     # the output folder is <out>/<name> (default out: sweeps_out)
    envs:                           # env ids with gym.make kwargs (a task variant per entry)
      - {id: LMRobot-R1-v0}
      - {id: LMRobot-R1-v0, kwargs: {control: torque}}
    algorithms:                     # trainers: ppo (scratch), ppo_bc (PPO from a BC clone), bc
      - {name: ppo, trainer: ppo, timesteps: 400000}             # controls: [mode, torque] (default)
      - {name: ppo_bc, trainer: ppo_bc, timesteps: 200000, hyperparams: {learning_rate: 1.0e-4},
         bc: {demos: 200, dagger: 4}, warmstart_std: 0.3}        # cloning trainers: mode control only
    seeds: [0, 1, 2, 3, 4]
    train: {eval_freq: 20000, eval_episodes: 20, n_envs: 8}    # TrainConfig fields for every trial
    search:                         # optional, over PPO keyword arguments
      grid: {learning_rate: [3.0e-4, 1.0e-4]}                  # every point x every trial
      # or: optuna: {num_samples: 8, space: {learning_rate: [loguniform, 1.0e-5, 1.0e-3]}}
    evaluation: {oracles: [stroke], random: true, tasks: 100, task_set: 0}
    resources: {cpu: 1}             # per trial

Each training run is one Ray Tune trial (``tune.with_resources``) running
:func:`agents.train.train` (or the cloning recipe), writing the same run layout as
``scripts/train_ppo.py`` under ``<sweep>/runs`` and reporting its learning progress
with ``tune.report`` from a training callback. A finished trial leaves ``trial.json``
in its run directory and is skipped when the sweep runs again; an interrupted one
resumes from its run directory (``model.zip`` or its newest checkpoint). Evaluation
runs as Ray tasks on the same seeded tasks for every policy; the report
(:mod:`agents.report`) goes to ``<sweep>/report.md``, per variant tables, CSVs and
plots under ``<sweep>/report/``, and ``<sweep>/summary.csv``.
"""
from __future__ import annotations

import glob
import itertools
import json
import os
import re
import secrets
import shutil
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from lm_envs.extras import require

TRAINERS = ("ppo", "ppo_bc", "bc")
TOP_KEYS = {"name", "out", "envs", "algorithms", "seeds", "train", "search", "evaluation", "resources"}
ALGO_KEYS = {"name", "trainer", "timesteps", "hyperparams", "bc", "warmstart_std", "critic_warmup", "no_curriculum",
             "controls"}
CLONING = ("ppo_bc", "bc")      # trainers that clone the (mode-control) feedback oracle
EVAL_KEYS = {"oracles", "random", "tasks", "task_set", "sampled", "max_steps"}
RESOURCE_KEYS = {"cpu", "gpu"}
OPTUNA_KEYS = {"num_samples", "space", "metric", "mode"}
BC_KEYS = {"demos", "dagger", "dagger_episodes", "epochs", "refit_epochs", "expert"}
DONE_FILE = "trial.json"


# ------------------------------------------------------------------ the file
@dataclass
class SweepSpec:
    """A validated sweep file (see the module docstring)."""

    name: str
    out: str
    envs: list[dict]
    algorithms: list[dict]
    seeds: list[int]
    train: dict = field(default_factory=dict)
    search: dict = field(default_factory=dict)
    evaluation: dict = field(default_factory=dict)
    resources: dict = field(default_factory=lambda: {"cpu": 1})

    @property
    def root(self) -> str:
        return os.path.abspath(os.path.join(self.out, self.name))


def _unknown(found: set, valid: set, where: str) -> None:
    bad = sorted(set(found) - valid)
    if bad:
        raise ValueError(f"{where}: unknown key(s) {bad}; valid: {sorted(valid)}")


def load_sweep(path: str, out: str | None = None) -> SweepSpec:
    """Read and check a sweep file; every problem raises ValueError naming it."""
    yaml = require("yaml", "train", "reading sweep files")
    with open(path) as fh:
        raw = yaml.safe_load(fh) or {}
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: a sweep file is a mapping with keys {sorted(TOP_KEYS)}")
    _unknown(set(raw), TOP_KEYS, path)
    for key in ("name", "envs", "algorithms", "seeds"):
        if not raw.get(key):
            raise ValueError(f"{path}: '{key}' is required")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", str(raw["name"])):
        raise ValueError(f"{path}: name {raw['name']!r} must be a plain folder name")
    envs = []
    for e in raw["envs"]:
        e = {"id": e} if isinstance(e, str) else dict(e)
        _unknown(set(e), {"id", "kwargs"}, f"{path}: envs entry {e}")
        _check_env_id(e.get("id"), path)
        if not isinstance(e.get("kwargs") or {}, dict):
            raise ValueError(f"{path}: envs entry {e['id']}: kwargs must be a mapping, got {e['kwargs']!r}")
        kwargs = dict(e.get("kwargs") or {})
        from agents.config import CONTROLS
        if kwargs.get("control", "mode") not in CONTROLS:
            raise ValueError(f"{path}: envs entry {e['id']}: control={kwargs['control']!r} is not valid; choose one "
                             f"of {list(CONTROLS)}")
        envs.append({"id": str(e["id"]), "kwargs": kwargs})
    algos = []
    for a in raw["algorithms"]:
        a = {"name": a, "trainer": a} if isinstance(a, str) else dict(a)
        _unknown(set(a), ALGO_KEYS, f"{path}: algorithms entry {a.get('name')}")
        a.setdefault("trainer", a.get("name"))
        if a["trainer"] not in TRAINERS:
            raise ValueError(f"{path}: trainer {a['trainer']!r} is not valid; choose one of {list(TRAINERS)}")
        _unknown(set(a.get("bc") or {}), BC_KEYS, f"{path}: bc of {a['name']}")
        steps = a.get("timesteps")
        if isinstance(steps, dict):
            unknown_ids = sorted(set(steps) - {e["id"] for e in envs})
            if unknown_ids:
                raise ValueError(f"{path}: {a['name']}: timesteps for {unknown_ids}, which are not among the envs")
        for v in (steps.values() if isinstance(steps, dict) else [steps]):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{path}: {a['name']}: timesteps must be an int >= 1 or a mapping env id -> int, "
                                 f"got {v!r}")
        a["controls"] = list(a.get("controls") or (["mode"] if a["trainer"] in CLONING else ["mode", "torque"]))
        from agents.config import CONTROLS
        bad = [c for c in a["controls"] if c not in CONTROLS]
        if bad:
            raise ValueError(f"{path}: {a['name']}: controls {bad} are not valid; choose from {list(CONTROLS)}")
        if not isinstance(a.get("hyperparams") or {}, dict):
            raise ValueError(f"{path}: {a['name']}: hyperparams must be a mapping of PPO arguments")
        if a["trainer"] in CLONING and a["controls"] != ["mode"]:
            raise ValueError(f"{path}: {a['name']}: the {a['trainer']} trainer clones the mode-control oracle; "
                             f"its controls can only be ['mode']")
        algos.append(a)
    pairs = [(a["name"], c) for a in algos for c in a["controls"]]
    if len(set(pairs)) != len(pairs):
        raise ValueError(f"{path}: two algorithms share a name and a control; names must be unique per control")
    seeds = raw["seeds"]
    if not (isinstance(seeds, list) and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                            for s in seeds)):
        raise ValueError(f"{path}: seeds must be a list of ints >= 0, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{path}: seeds {seeds!r} repeat a seed: two trials would write one run directory")
    evaluation = {"oracles": ["stroke"], "random": True, "tasks": 100, "task_set": 0, "sampled": False,
                  "max_steps": None, **(raw.get("evaluation") or {})}
    _unknown(set(evaluation), EVAL_KEYS, f"{path}: evaluation")
    _check_evaluation(evaluation, path)
    search = dict(raw.get("search") or {})
    _unknown(set(search), {"grid", "optuna"}, f"{path}: search")
    _check_search(search, path)
    resources = dict(raw.get("resources") or {})
    _unknown(set(resources), RESOURCE_KEYS, f"{path}: resources")
    for k, v in resources.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ValueError(f"{path}: resources {k} must be a number > 0, got {v!r}")
    if "grid" in search and "optuna" in search:
        raise ValueError(f"{path}: search takes a grid or an optuna space, not both")
    if "optuna" in search and (len(envs) != 1 or len(algos) != 1):
        raise ValueError(f"{path}: an optuna search needs exactly one env and one algorithm")
    spec = SweepSpec(name=str(raw["name"]), out=out or raw.get("out") or "sweeps_out", envs=envs, algorithms=algos,
                     seeds=list(seeds), train=dict(raw.get("train") or {}), search=search, evaluation=evaluation,
                     resources={"cpu": 1, **resources})
    trials = trial_configs(spec)
    if not trials:
        raise ValueError(f"{path}: no trial: no algorithm applies to any env's control")
    for trial in trials:       # every trial must be a valid training config
        train_config(trial)
    return spec


def _check_env_id(env_id: Any, path: str) -> None:
    import gymnasium as gym

    import lm_envs
    try:
        gym.spec(str(env_id))
    except gym.error.Error:
        raise ValueError(f"{path}: env id {env_id!r} is not registered; lm_envs ids: "
                         f"{list(lm_envs.ENV_IDS + lm_envs.OBSTACLE_ENV_IDS)}") from None


def _check_evaluation(ev: dict, path: str) -> None:
    from baselines import ORACLE_METHODS

    if not isinstance(ev["oracles"], list) or any(o not in ORACLE_METHODS for o in ev["oracles"]):
        raise ValueError(f"{path}: evaluation oracles {ev['oracles']!r} must be a list from {list(ORACLE_METHODS)}")
    for k in ("random", "sampled"):
        if not isinstance(ev[k], bool):
            raise ValueError(f"{path}: evaluation {k} must be true or false, got {ev[k]!r}")
    for k, lo in (("tasks", 1), ("task_set", 0), ("max_steps", 1)):
        v = ev[k]
        if (v is not None or k != "max_steps") and (isinstance(v, bool) or not isinstance(v, int) or v < lo):
            raise ValueError(f"{path}: evaluation {k} must be an int >= {lo}, got {v!r}")


def _check_search(search: dict, path: str) -> None:
    from agents.train import check_ppo_values

    for key, values in (search.get("grid") or {}).items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"{path}: search grid {key} must be a non-empty list of values, got {values!r}")
        for v in values:
            check_ppo_values({key: v})
    if "optuna" in search:
        opt = search["optuna"]
        if not isinstance(opt, dict):
            raise ValueError(f"{path}: search optuna must be a mapping with keys {sorted(OPTUNA_KEYS)}")
        _unknown(set(opt), OPTUNA_KEYS, f"{path}: search optuna")
        n = opt.get("num_samples", 4)
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"{path}: search optuna num_samples must be an int >= 1, got {n!r}")


def _grid_points(spec: SweepSpec) -> list[dict]:
    grid = spec.search.get("grid") or {}
    keys = sorted(grid)
    return [dict(zip(keys, values)) for values in itertools.product(*(grid[k] for k in keys))] or [{}]


def _suffix(values: dict) -> str:
    return "".join(f"-{k}={v}" for k, v in sorted(values.items()))


def _tag(algo: dict, point: dict, env: dict) -> str:
    """The run tag: the algorithm, its grid point and the env kwargs (a task variant),
    so that trials write the ``runs/<env id>/<tag>/seed<k>`` layout of train_ppo.py."""
    return algo["name"] + _suffix(point) + _suffix(env["kwargs"])


def _variant(env: dict) -> str:
    """A folder name for an env id with its kwargs (a task variant)."""
    return env["id"] + _suffix(env["kwargs"])


def trial_configs(spec: SweepSpec) -> list[dict]:
    """One dict per training run: envs × algorithms × grid points × seeds."""
    out = []
    for env, algo, point, seed in itertools.product(spec.envs, spec.algorithms, _grid_points(spec), spec.seeds):
        if env["kwargs"].get("control", "mode") not in algo["controls"]:
            continue
        out.append({"root": spec.root, "variant": _variant(env), "env_id": env["id"], "env_kwargs": env["kwargs"],
                    "algo": algo["name"], "trainer": algo["trainer"], "tag": _tag(algo, point, env), "seed": seed,
                    "timesteps": _steps(algo, env), "overrides": {**(algo.get("hyperparams") or {}), **point},
                    "bc": dict(algo.get("bc") or {}), "warmstart_std": float(algo.get("warmstart_std", 0.0)),
                    "critic_warmup": algo.get("critic_warmup"), "no_curriculum": bool(algo.get("no_curriculum",
                                                                                              algo["trainer"] == "ppo_bc")),
                    "train": dict(spec.train)})
    return out


def _steps(algo: dict, env: dict) -> int | None:
    steps = algo.get("timesteps")
    return steps.get(env["id"]) if isinstance(steps, dict) else steps


def select(trials: list[dict], only: dict[str, list[str]] | None) -> list[dict]:
    """The trials matching every ``only`` filter (keys: env, algo, control, seed), e.g.
    ``{"env": ["LMRobot-R1-v0"], "algo": ["ppo"]}``: a part of a sweep."""
    if not only:
        return trials
    fields = {"env": lambda t: t["env_id"], "algo": lambda t: t["algo"],
              "control": lambda t: t["env_kwargs"].get("control", "mode"), "seed": lambda t: str(t["seed"])}
    bad = sorted(set(only) - set(fields))
    if bad:
        raise ValueError(f"--only: unknown key(s) {bad}; valid: {sorted(fields)}")
    out = [t for t in trials if all(fields[k](t) in set(v) for k, v in only.items())]
    if not out:
        raise ValueError(f"--only {only} selects no trial")
    return out


def run_dir_of(trial: dict) -> str:
    """``<sweep>/runs/<env id>/<tag>/seed<k>``: the layout of train_ppo.py."""
    return os.path.join(trial["root"], "runs", trial["env_id"], trial["tag"], f"seed{trial['seed']}")


def train_config(trial: dict, resume: bool = False, timesteps: int | None = None) -> Any:
    """The :class:`agents.train.TrainConfig` of a trial (checked; a bc trial's config
    is checked for its env and hyperparameters too)."""
    from agents.train import TrainConfig

    extra = dict(trial["train"])
    extra.pop("progress_bar", None)
    if trial["critic_warmup"] is not None:
        extra["critic_warmup"] = int(trial["critic_warmup"])
    try:
        cfg = TrainConfig(env_id=trial["env_id"], env_kwargs=dict(trial["env_kwargs"]), seed=trial["seed"],
                          timesteps=timesteps or trial["timesteps"], out=os.path.join(trial["root"], "runs"),
                          tag=trial["tag"], overrides={} if resume else dict(trial["overrides"]), resume=resume,
                          no_curriculum=trial["no_curriculum"], warmstart_std=trial["warmstart_std"],
                          progress_bar=False, **extra)
    except TypeError as err:
        raise ValueError(f"train: {err} (valid: the fields of agents.train.TrainConfig)") from None
    if not resume:
        cfg.check()
    return cfg


# --------------------------------------------------------------- the trials
def tune_report_callback(run_dir: str) -> Any:
    """An SB3 callback that reports learning progress to Ray Tune after every rollout:
    timesteps, the rollout success rate and mean return, and the success of the run's
    last evaluation (its ``eval/evaluations.npz``)."""
    from ray import tune
    from stable_baselines3.common.callbacks import BaseCallback

    log = os.path.join(run_dir, "eval", "evaluations.npz")

    class TuneReport(BaseCallback):
        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            metrics = {"timesteps": int(self.num_timesteps)}
            if self.model.ep_info_buffer:
                metrics["ep_rew_mean"] = float(np.mean([ep["r"] for ep in self.model.ep_info_buffer]))
            if self.model.ep_success_buffer:
                metrics["rollout_success"] = float(np.mean(self.model.ep_success_buffer))
            if os.path.isfile(log):
                successes = np.load(log).get("successes")
                if successes is not None and len(successes):
                    metrics["eval_success"] = float(np.mean(successes[-1]))
            tune.report(metrics)

    return TuneReport()


def _latest_checkpoint(run_dir: str) -> int | None:
    steps = [int(m.group(1)) for f in glob.glob(os.path.join(run_dir, "checkpoints", "model_*_steps.zip"))
             if (m := re.search(r"model_(\d+)_steps\.zip$", f))]
    return max(steps) if steps else None


def _resume_point(run_dir: str) -> bool:
    """Make ``model.zip`` the newest saved state of an interrupted run; False if none."""
    if os.path.isfile(os.path.join(run_dir, "model.zip")):
        return True
    step = _latest_checkpoint(run_dir)
    if step is None:
        return False
    ck = os.path.join(run_dir, "checkpoints")
    shutil.copy(os.path.join(ck, f"model_{step}_steps.zip"), os.path.join(run_dir, "model.zip"))
    vn = os.path.join(ck, f"model_vecnormalize_{step}_steps.pkl")
    if os.path.isfile(vn):
        shutil.copy(vn, os.path.join(run_dir, "vecnormalize.pkl"))
    return True


def run_trial(config: dict) -> dict:
    """The Ray Tune trainable: one training run, skipped if finished, resumed if interrupted."""
    from ray import tune

    trial = config["trial"]
    trial = {**trial, "overrides": {**trial["overrides"], **config.get("search", {})}}
    run_dir = run_dir_of(trial)
    done = os.path.join(run_dir, DONE_FILE)
    if os.path.isfile(done):
        with open(done) as fh:
            summary = json.load(fh)
        tune.report({**summary["metrics"], "skipped": 1})
        return summary["metrics"]
    os.makedirs(run_dir, exist_ok=True)
    t0 = time.time()
    if trial["trainer"] == "bc":
        result = _train_clone(trial, run_dir)
    else:
        result = _train_ppo(trial, run_dir)
    wall = time.time() - t0
    metrics = {**result, "wall_time_s": wall, "skipped": 0}
    with open(done, "w") as fh:
        json.dump({"trial": trial, "metrics": metrics}, fh, indent=1, default=str)
    tune.report(metrics)
    return metrics


def _train_ppo(trial: dict, run_dir: str) -> dict:
    from stable_baselines3 import PPO

    from agents.train import train

    bc_dir = None
    if trial["trainer"] == "ppo_bc":
        bc_dir = os.path.join(run_dir, "clone")
        if not os.path.isfile(os.path.join(bc_dir, "agent.json")):
            _train_clone(trial, bc_dir)
    resume = _resume_point(run_dir)
    todo = trial["timesteps"]
    if resume:
        done_steps = PPO.load(os.path.join(run_dir, "model.zip"), device="cpu").num_timesteps
        todo = (trial["timesteps"] or 0) - done_steps if trial["timesteps"] else None
    if resume and todo is not None and todo <= 0:
        from agents.train import TrainResult
        result = TrainResult(run_dir, None, 0, 0.0, False)
    else:
        cfg = train_config(trial, resume=resume, timesteps=todo)
        cfg.bc_warmstart = bc_dir if not resume else None
        result = train(cfg, callbacks=[tune_report_callback(run_dir)])
    ev = os.path.join(run_dir, "eval", "evaluations.npz")
    success = float(np.mean(np.load(ev)["successes"][-1])) if os.path.isfile(ev) else float("nan")
    return {"timesteps_trained": int(result.timesteps), "eval_success": success}


def _train_clone(trial: dict, out_dir: str) -> dict:
    from agents.bc import clone_oracle, save_bc
    from agents.config import episode_limit, load_hyperparams
    from agents.demos import oracle_pairs

    bc = {"demos": 200, "dagger": 4, "dagger_episodes": 50, "epochs": 150, "refit_epochs": 50, "expert": "feedback",
          **trial["bc"]}
    obs, act = oracle_pairs(trial["env_id"], bc["expert"], bc["demos"])
    res = clone_oracle(trial["env_id"], obs, act, bc["expert"], bc["dagger"], bc["dagger_episodes"], bc["epochs"],
                       bc["refit_epochs"], trial["seed"], log=None)
    hp = load_hyperparams(trial["env_id"])
    save_bc(res.result, out_dir, trial["env_id"], hp["env_wrapper"], episode_limit(trial["env_id"]),
            expert=bc["expert"], pairs=len(res.observations))
    return {"pairs": len(res.observations), "rollout_success": res.history[-1]["rollout_success"]
            if res.history else float("nan")}


# ------------------------------------------------------------ the evaluation
def evaluate_spec(variant: dict, spec: str, evaluation: dict, cache: str | None = None
                  ) -> tuple[str, list[tuple[str, str, list]]]:
    """Evaluate one policy spec on the variant's seeded tasks (a Ray task's body).

    ``cache``: a folder for the episodes; a result is reused while the policy (for a
    run: its model.zip) and the evaluation settings are unchanged."""
    import hashlib

    from agents.evaluation import Episode

    path = None
    if cache:
        model = spec.partition(":")[2]
        stamp = os.path.getmtime(os.path.join(model, "model.zip")) if spec.startswith("agent:") else 0
        key = json.dumps([variant, spec, evaluation, stamp], sort_keys=True, default=str)
        path = os.path.join(cache, hashlib.sha256(key.encode()).hexdigest()[:20] + ".json")
        if os.path.isfile(path):
            with open(path) as fh:
                saved = json.load(fh)
            return spec, [(g, n, [Episode(**e) for e in eps]) for g, n, eps in saved]
    result = _evaluate(variant, spec, evaluation)
    if path:
        os.makedirs(cache, exist_ok=True)
        with open(path, "w") as fh:
            json.dump([(g, n, [e.row() for e in eps]) for g, n, eps in result], fh)
    return spec, result


def _evaluate(variant: dict, spec: str, evaluation: dict) -> list[tuple[str, str, list]]:
    import lm_envs  # noqa: F401  (registers the envs in the Ray worker)
    from agents.config import episode_limit
    from agents.evaluation import run_episodes
    from agents.policies import make_agent_env, policies_from_spec

    env_id = variant["id"]
    limit = evaluation["max_steps"] or episode_limit(env_id)
    out = []
    for entry in policies_from_spec(spec, env_id):
        for sampled in ((False, True) if (evaluation["sampled"] and entry.agent) else (False,)):
            eps = run_episodes(lambda: make_agent_env(env_id, entry.agent, max_episode_steps=limit, **entry.env_kwargs),
                               entry.policy,
                               entry.name, evaluation["tasks"], evaluation["task_set"], deterministic=not sampled)
            out.append((entry.group + (" (sampled)" if sampled else ""), entry.name, eps))
    return out


def evaluation_jobs(spec: SweepSpec) -> list[tuple[list[str], dict, str]]:
    """(variants, env, policy spec) triples: the oracles and random once per env id,
    shared by its variants (they act in mode control on the same seeded tasks), and
    every finished run of every variant."""
    jobs = []
    ev = spec.evaluation
    for env_id in dict.fromkeys(e["id"] for e in spec.envs):
        variants = [_variant(e) for e in spec.envs if e["id"] == env_id]
        base = {"id": env_id, "kwargs": {}}
        jobs += [(variants, base, f"oracle:{m}") for m in ev["oracles"]]
        if ev["random"]:
            jobs.append((variants, base, "random"))
    for trial in trial_configs(spec):
        run_dir = run_dir_of(trial)
        if os.path.isfile(os.path.join(run_dir, DONE_FILE)) and os.path.isfile(os.path.join(run_dir, "agent.json")):
            jobs.append(([trial["variant"]], {"id": trial["env_id"], "kwargs": trial["env_kwargs"]},
                         f"agent:{run_dir}"))
    return jobs


# ------------------------------------------------------------------ the sweep
@dataclass
class SweepResult:
    root: str
    report: str                       # path of report.md
    trials: int
    trained: int                      # trials that trained in this call (not skipped)
    errors: dict[str, str]            # tag/seed -> error of failed trials


def run_sweep(spec: SweepSpec, address: str | None = None, resume: bool = False,
              max_concurrent: int | None = None, verbose: int = 1,
              only: dict[str, list[str]] | None = None) -> SweepResult:
    """Run the sweep's trials (``only``: a part of them, see :func:`select`) on Ray
    Tune, evaluate everything the sweep has finished so far, write the report."""
    ray = require("ray", "sweep", "sweeps")
    from ray import tune

    root = spec.root
    trials = select(trial_configs(spec), only)
    name = "ray" if not only else "ray-" + "-".join(f"{k}={','.join(sorted(v))}" for k, v in sorted(only.items()))
    exp_dir = os.path.join(root, name)
    if os.path.isdir(exp_dir) and not resume:
        raise ValueError(f"{exp_dir} already holds this sweep: pass --resume to continue it, or choose another --out")
    os.makedirs(root, exist_ok=True)
    with open(os.path.join(root, "sweep.json"), "w") as fh:          # what this sweep ran
        json.dump(asdict(spec), fh, indent=1)
    if not ray.is_initialized():
        if address:
            ray.init(address=address, include_dashboard=False, log_to_driver=verbose > 1)
        else:
            init_local_ray(log_to_driver=verbose > 1)
    trainable = tune.with_resources(run_trial, {"cpu": float(spec.resources.get("cpu", 1))})
    param_space: dict[str, Any] = {"trial": tune.grid_search(trials)}
    tune_config = tune.TuneConfig(max_concurrent_trials=max_concurrent, reuse_actors=False)
    if "optuna" in spec.search:
        param_space["search"], tune_config = _optuna(spec, max_concurrent)
        param_space["trial"] = trials[0]
    run_config = tune.RunConfig(name=name, storage_path=root, verbose=verbose,
                                failure_config=tune.FailureConfig(max_failures=0))
    if resume and tune.Tuner.can_restore(exp_dir):
        tuner = tune.Tuner.restore(exp_dir, trainable, resume_unfinished=True, resume_errored=True)
    else:
        tuner = tune.Tuner(trainable, param_space=param_space, tune_config=tune_config, run_config=run_config)
    started = time.time()
    grid = tuner.fit()
    errors = {}
    for res in grid:
        if res.error is not None:
            t = res.config.get("trial", {})
            errors[f"{t.get('env_id')}/{t.get('tag')}/seed{t.get('seed')}"] = f"{type(res.error).__name__}: {res.error}"
    trained = sum(1 for t in trials if os.path.isfile(done := os.path.join(run_dir_of(t), DONE_FILE))
                  and os.path.getmtime(done) >= started)
    report = write_sweep_report(spec, _evaluate_all(spec), errors)
    return SweepResult(root, report, len(trials), trained, errors)


def init_local_ray(num_cpus: int | None = None, log_to_driver: bool = False) -> None:
    """Start this process's own Ray instance ("local", never one that happens to run on
    the machine) with Ray's token authentication: a fresh random token for this
    process, which Ray's processes inherit, so a client without it is refused
    (``ray.exceptions.AuthenticationError``). Ray's servers listen on every interface
    (Ray offers no loopback-only bind); the token is what keeps others out. A user's
    own RAY_AUTH_MODE / RAY_AUTH_TOKEN are kept."""
    ray = require("ray", "sweep", "sweeps")
    if tuple(int(x) for x in ray.__version__.split(".")[:2]) < (2, 52):
        raise ValueError(f"sweeps need Ray >= 2.52 (token authentication); this is Ray {ray.__version__}: "
                         f"pip install -e '.[sweep]'")
    os.environ.setdefault("RAY_AUTH_MODE", "token")
    if os.environ["RAY_AUTH_MODE"] == "token" and not (os.environ.get("RAY_AUTH_TOKEN")
                                                       or os.environ.get("RAY_AUTH_TOKEN_PATH")):
        os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)
    ray.init(address="local", include_dashboard=False, log_to_driver=log_to_driver,
             num_cpus=num_cpus or os.cpu_count())


def _optuna(spec: SweepSpec, max_concurrent: int | None) -> tuple[dict, Any]:
    require("optuna", "sweep", "Optuna searches")
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    opt = dict(spec.search["optuna"])
    kinds = {"loguniform": tune.loguniform, "uniform": tune.uniform, "choice": tune.choice,
             "randint": tune.randint}
    space = {}
    for key, value in (opt.get("space") or {}).items():
        kind, *args = value
        if kind not in kinds:
            raise ValueError(f"optuna space {key}: {kind!r} is not valid; choose one of {sorted(kinds)}")
        space[key] = kinds[kind](args) if kind == "choice" else kinds[kind](*args)
    search = OptunaSearch(metric=opt.get("metric", "eval_success"), mode=opt.get("mode", "max"),
                          seed=spec.seeds[0])
    return space, tune.TuneConfig(search_alg=search, num_samples=int(opt.get("num_samples", 4)),
                                  max_concurrent_trials=max_concurrent)


def _evaluate_all(spec: SweepSpec) -> dict[str, dict[str, list[list]]]:
    """Run the evaluation jobs as Ray tasks; {variant: {group: [episodes per seed]}}."""
    import ray

    task = ray.remote(num_cpus=1)(evaluate_spec)
    cache = os.path.join(spec.root, "eval_cache")
    refs = [(variants, task.remote(env, s, spec.evaluation, cache)) for variants, env, s in evaluation_jobs(spec)]
    out: dict[str, dict[str, list[list]]] = {}
    for variants, ref in refs:
        _, entries = ray.get(ref)
        for group, _name, eps in entries:
            for v in variants:
                out.setdefault(v, {}).setdefault(group, []).append(eps)
    return out


def write_sweep_report(spec: SweepSpec, groups_by_variant: dict, errors: dict[str, str]) -> str:
    """report.md (per variant: the evaluation table; a summary table; failed trials),
    summary.csv, and per variant results.md, episodes.csv and plots."""
    import csv

    from agents.report import results_table, write_csv, write_plots

    root = spec.root
    lines = [f"# Sweep {spec.name}", "", f"{len(trial_configs(spec))} trials; evaluation on "
             f"{spec.evaluation['tasks']} tasks of task set {spec.evaluation['task_set']} per variant.", ""]
    summary = []
    for variant, groups in groups_by_variant.items():
        groups = _ordered(groups)
        folder = os.path.join(root, "report", variant)
        os.makedirs(folder, exist_ok=True)
        table = results_table(groups)
        with open(os.path.join(folder, "results.md"), "w") as fh:
            fh.write(f"{variant}\n\n{table}\n")
        write_csv(groups, os.path.join(folder, "episodes.csv"))
        env_id = _env_id_of(spec, variant)
        write_plots(groups, folder, {g: _run_dirs(root, env_id, g) for g in groups       # learning curves
                                     if not g.startswith(("oracle", "random")) and not g.endswith("(sampled)")})
        lines += [f"## {variant}", "", table, ""]
        summary += _summary_rows(root, variant, env_id, groups, _reference(spec, variant, groups))
    lines += ["## Summary", "", "Time and normalised success are relative to the variant's reference oracle: the "
              "first oracle acting in the variant's control (the dynamic oracle in torque control).", "",
              "| variant | policy | seeds | success IQM [95 % CI] | per seed | oracle-normalised IQM | "
              "reference | time / reference | slip events | mode switches | wall time per run [min] |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary:
        lines.append(f"| {r['variant']} | {r['policy']} | {r['seeds']} | {r['success_iqm']} | {r['success_per_seed']} | "
                     f"{r['normalised_iqm']} | {r['reference']} | {r['time_over_oracle']} | {r['slip_events']:.2f} | "
                     f"{r['switches']:.1f} | {r['wall_time_min']} |")
    if errors:
        lines += ["", "## Failed trials", ""] + [f"* `{k}`: {v}" for k, v in sorted(errors.items())]
    path = os.path.join(root, "report.md")
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    if summary:
        with open(os.path.join(root, "summary.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(summary[0]))
            w.writeheader()
            w.writerows(summary)
    return path


def _reference(spec: SweepSpec, variant: str, groups: dict) -> str | None:
    """The variant's reference oracle group: the first oracle acting in the variant's
    control (baselines.ORACLE_CONTROL), else the first oracle."""
    from baselines import ORACLE_CONTROL

    control = next(e for e in spec.envs if _variant(e) == variant).get("kwargs", {}).get("control", "mode")
    oracles = [g for g in groups if g.startswith("oracle:")]
    same = [g for g in oracles if ORACLE_CONTROL.get(g.split(":", 1)[1]) == control]
    return (same or oracles or [None])[0]


def _summary_rows(root: str, variant: str, env_id: str, groups: dict, oracle: str | None) -> list[dict]:
    """One summary row per policy of a variant (statistics as agents.report's table),
    relative to the reference oracle group ``oracle``."""
    from agents.evaluation import oracle_normalised, stratified_bootstrap_ci, summarise
    from agents.report import time_ratios

    ref = float(np.mean([e.success for e in groups[oracle][0]])) if oracle else float("nan")
    rnd = float(np.mean([e.success for e in groups["random"][0]])) if "random" in groups else 0.0
    rows = []
    for g, per_seed in groups.items():
        rates = np.array([[float(np.mean([e.success for e in eps]))] for eps in per_seed])
        point, lo, hi = stratified_bootstrap_ci(rates)
        norm = "–"
        if oracle and ref > rnd:
            n_point, n_lo, n_hi = stratified_bootstrap_ci(oracle_normalised(rates, ref, rnd))
            norm = f"{n_point:.2f} [{n_lo:.2f}, {n_hi:.2f}]"
        ratios = time_ratios(per_seed, groups[oracle][0]) if oracle else []
        walls = [w for w in (_wall_time(root, env_id, g, eps[0].policy) for eps in per_seed) if w is not None]
        s = summarise([e for eps in per_seed for e in eps])
        rows.append({"variant": variant, "policy": g, "seeds": len(per_seed), "reference": oracle or "–",
                     "success_iqm": f"{100 * point:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]",
                     "success_per_seed": " ".join(f"{100 * r[0]:.0f}" for r in rates), "normalised_iqm": norm,
                     "time_over_oracle": f"{np.mean(ratios):.2f}" if ratios else "–",
                     "slip_events": s["slip_events"], "switches": s["switches"],
                     "wall_time_min": f"{np.mean(walls) / 60:.1f}" if walls else "–"})
    return rows


def _env_id_of(spec: SweepSpec, variant: str) -> str:
    return next(e["id"] for e in spec.envs if _variant(e) == variant)


def _ordered(groups: dict) -> dict:
    """Oracles first (the first oracle is the reference), then random, then the rest."""
    key = {g: (0 if g.startswith("oracle") else 1 if g == "random" else 2) for g in groups}
    return {g: groups[g] for g in sorted(groups, key=lambda g: key[g])}


def _run_dirs(root: str, env_id: str, group: str) -> list[str]:
    return sorted(glob.glob(os.path.join(root, "runs", env_id, group, "seed*")))


def _wall_time(root: str, env_id: str, group: str, name: str) -> float | None:
    seed = name.split(":")[-1]
    done = os.path.join(root, "runs", env_id, group, seed, DONE_FILE)
    if not os.path.isfile(done):
        return None
    with open(done) as fh:
        return float(json.load(fh)["metrics"].get("wall_time_s", float("nan")))


