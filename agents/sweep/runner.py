"""Running a sweep on Ray Tune: the trainable, its training and evaluation, resume, local Ray with token authentication (agents.sweep)."""
from __future__ import annotations

import glob
import json
import os
import re
import secrets
import shutil
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from lm_envs.extras import require
from agents.sweep.spec import (BC_DEFAULTS, DONE_FILE, SweepSpec, _steps, _variant, run_dir_of, select,  # noqa: F401
                               train_config, trial_configs, variant_oracles)
from agents.sweep.report import write_sweep_report


REPORT_SECONDS = 5.0     # [s] at most one progress report per this much wall time: an off-policy rollout
                         # ends after every env step, and each report reads the run's evaluations


def tune_report_callback(run_dir: str, every: float = REPORT_SECONDS) -> Any:
    """An SB3 callback that reports learning progress to Ray Tune at the end of a
    rollout when ``every`` seconds have passed since its last report, and at the end
    of training: timesteps, the rollout success rate and mean return, and the success
    of the run's last evaluation (its ``eval/evaluations.npz``)."""
    from ray import tune
    from stable_baselines3.common.callbacks import BaseCallback

    log = os.path.join(run_dir, "eval", "evaluations.npz")

    class TuneReport(BaseCallback):
        last = -float("inf")

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            if time.monotonic() - self.last >= every:
                self._report()

        def _on_training_end(self) -> None:
            self._report()

        def _report(self) -> None:
            self.last = time.monotonic()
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
    elif trial["trainer"] == "offline":
        result = _train_offline(trial, run_dir)
    else:
        result = _train_sb3(trial, run_dir)
    wall = time.time() - t0
    metrics = {**result, "wall_time_s": wall, "skipped": 0}
    with open(done, "w") as fh:
        json.dump({"trial": trial, "metrics": metrics}, fh, indent=1, default=str)
    tune.report(metrics)
    return metrics


def _train_sb3(trial: dict, run_dir: str) -> dict:
    """A PPO (from scratch, from a clone, guided), SAC or TD3 trial."""
    from agents.sweep.spec import OFF_POLICY
    from agents.train import ALGORITHM_CLASSES, train

    bc_dir = None
    if trial["trainer"] == "ppo_bc":
        bc_dir = os.path.join(run_dir, "clone")
        if not os.path.isfile(os.path.join(bc_dir, "agent.json")):
            _train_clone(trial, bc_dir)
    resume = _resume_point(run_dir)
    todo = trial["timesteps"]
    if resume:
        cls = ALGORITHM_CLASSES[trial["trainer"] if trial["trainer"] in OFF_POLICY else "ppo"]
        done_steps = cls.load(os.path.join(run_dir, "model.zip"), device="cpu").num_timesteps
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
    """A cloning trial (or a ppo_bc trial's clone): demonstrations of the ``bc.expert``
    oracle in its own control, BC, ``bc.dagger`` DAgger rounds; saved as an agent."""
    from agents.bc import clone_oracle, clone_setup, save_bc
    from agents.config import episode_limit

    bc = {**BC_DEFAULTS, **trial["bc"]}
    obs, act = demo_pairs(trial["root"], trial["env_id"], bc["expert"], bc["demos"])
    res = clone_oracle(trial["env_id"], obs, act, bc["expert"], bc["dagger"], bc["dagger_episodes"], bc["epochs"],
                       bc["refit_epochs"], trial["seed"], log=None, replan=bool(bc["replan"]))
    env_kwargs, hp = clone_setup(trial["env_id"], bc["expert"])
    save_bc(res.result, out_dir, trial["env_id"], hp["env_wrapper"], episode_limit(trial["env_id"]),
            expert=bc["expert"], pairs=len(res.observations), env_kwargs=env_kwargs)
    return {"pairs": len(res.observations), "rollout_success": res.history[-1]["rollout_success"]
            if res.history else float("nan")}


def demo_pairs(root: str, env_id: str, expert: str, episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """A cloning trial's demonstrations (:func:`agents.demos.oracle_pairs`), collected
    once per sweep into ``<root>/demos/<env id>/<expert>-<episodes>.npz`` and read from
    there by every other seed and trial of the same expert (so that they clone the same
    pairs: the geometric oracle's depend a little on the machine's load) and by a rerun."""
    from agents.demos import oracle_pairs

    path = os.path.join(root, "demos", env_id, f"{expert}-{episodes}.npz")
    if os.path.isfile(path):
        with np.load(path, allow_pickle=False) as f:
            return f["observations"], f["actions"]
    obs, act = oracle_pairs(env_id, expert, episodes)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path[:-4]}.{os.getpid()}.tmp.npz"             # written whole, then renamed: trials run at once
    np.savez(tmp, observations=obs, actions=act)
    os.replace(tmp, path)
    return obs, act


def _train_offline(trial: dict, run_dir: str) -> dict:
    """A d3rlpy trial (agents.offline) on its env family's dataset; an interrupted one starts again."""
    from agents.offline import train_offline
    from agents.sweep.spec import offline_config

    summary = train_offline(offline_config(trial), run_dir, log=None)
    return {"gradient_steps": summary["steps"], "transitions": summary["transitions"],
            "export_max_error": summary["export_max_error"]}


# ------------------------------------------------------------ the evaluation
def evaluate_spec(variant: dict, spec: str, evaluation: dict, cache: str | None = None
                  ) -> tuple[str, list[tuple[str, str, list]]]:
    """Evaluate one policy spec on the variant's seeded tasks (a Ray task's body).

    ``cache``: a folder for the episodes (:func:`agents.evaluation.cached_episodes`); a
    policy's episodes are reused while it (for a run: its saved files) and the
    evaluation settings are unchanged."""
    import lm_envs  # noqa: F401  (registers the envs in the Ray worker)
    from agents.config import episode_limit
    from agents.evaluation import cached_episodes, run_episodes, saved_at
    from agents.policies import make_agent_env, policies_from_spec

    env_id = variant["id"]
    limit = evaluation["max_steps"] or episode_limit(env_id)
    out = []
    for entry in policies_from_spec(spec, env_id):
        for sampled in ((False, True) if (evaluation["sampled"] and entry.agent and entry.agent.stochastic) else (False,)):
            def run(entry=entry, sampled=sampled) -> list:
                return run_episodes(lambda: make_agent_env(env_id, entry.agent, max_episode_steps=limit,
                                                           **entry.env_kwargs),
                                    entry.policy, entry.name, evaluation["tasks"], evaluation["task_set"],
                                    deterministic=not sampled)
            where = (os.path.abspath(entry.agent.path), saved_at(entry.agent.path)) if entry.agent is not None else None
            key = [variant, entry.name, where, entry.env_kwargs, evaluation, sampled]
            out.append((entry.group + (" (sampled)" if sampled else ""), entry.name, cached_episodes(cache, key, run)))
    return spec, out


def evaluation_jobs(spec: SweepSpec) -> list[tuple[list[str], dict, str]]:
    """(variants, env, policy spec) triples: the oracles and random once per env id,
    shared by its variants (they act in mode control on the same seeded tasks), and
    every finished run of every variant."""
    jobs = []
    ev = spec.evaluation
    for env_id in dict.fromkeys(e["id"] for e in spec.envs):
        entries = [e for e in spec.envs if e["id"] == env_id]
        base = {"id": env_id, "kwargs": {}}
        for m in dict.fromkeys(m for e in entries for m in variant_oracles(spec, e)):
            jobs.append(([_variant(e) for e in entries if m in variant_oracles(spec, e)], base, f"oracle:{m}"))
        variants = [_variant(e) for e in entries]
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
