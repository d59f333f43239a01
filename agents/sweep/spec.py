"""The sweep file: its schema, validation and the trials it expands to (agents.sweep)."""
from __future__ import annotations

import itertools
import os
import re
from dataclasses import dataclass, field
from typing import Any


from lm_envs.extras import require

TRAINERS = ("ppo", "ppo_bc", "bc", "sac", "td3", "offline")
OFF_POLICY = ("sac", "td3")     # trainers of agents.train's off-policy algorithms (conf file agents/hyperparams/<trainer>.yml)
TOP_KEYS = {"name", "out", "envs", "algorithms", "seeds", "train", "search", "evaluation", "resources"}
ALGO_KEYS = {"name", "trainer", "timesteps", "hyperparams", "bc", "warmstart_std", "critic_warmup", "no_curriculum",
             "controls", "guidance", "seeds", "envs", "offline", "obs_formats", "conf_file", "train"}
CLONING = ("ppo_bc", "bc")      # trainers that clone an oracle (bc.expert), in the expert's control
EVAL_KEYS = {"oracles", "random", "tasks", "task_set", "sampled", "max_steps"}
RESOURCE_KEYS = {"cpu", "gpu"}
OPTUNA_KEYS = {"num_samples", "space", "metric", "mode"}
BC_KEYS = {"demos", "dagger", "dagger_episodes", "epochs", "refit_epochs", "expert", "replan"}
# the cloning recipe's defaults (agents.bc.clone_oracle): 200 demonstrations of the
# feedback oracle, 150 epochs of BC, 4 DAgger rounds of 50 episodes, 50 epochs per refit
BC_DEFAULTS = {"demos": 200, "dagger": 4, "dagger_episodes": 50, "epochs": 150, "refit_epochs": 50,
               "expert": "feedback", "replan": False}
OFFLINE_KEYS = {"algo", "dataset", "steps", "batch_size", "hidden", "obs_clip"}    # the offline trainer (agents.offline, d3rlpy)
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
    envs = _read_envs(raw["envs"], path)
    algos = _read_algorithms(raw["algorithms"], envs, path)
    for e in envs:
        unknown = sorted(set(e["algorithms"] or []) - {a["name"] for a in algos})
        if unknown:
            raise ValueError(f"{path}: envs entry {e['id']}: algorithms {unknown} are not among the sweep's "
                             f"algorithms {[a['name'] for a in algos]}")
    pairs = [(a["name"], c) for a in algos for c in a["controls"]]
    if len(set(pairs)) != len(pairs):
        raise ValueError(f"{path}: two algorithms share a name and a control; names must be unique per control")
    seeds = raw["seeds"]
    _check_seeds(seeds, f"{path}: seeds")
    for a in algos:           # an algorithm may name its own seeds and a subset of the envs
        if a.get("seeds") is not None:
            _check_seeds(a["seeds"], f"{path}: {a['name']}: seeds")
        ids = {e["id"] for e in envs}
        if a.get("envs") is not None and not (isinstance(a["envs"], list) and set(a["envs"]) <= ids):
            raise ValueError(f"{path}: {a['name']}: envs must be a list of the sweep's env ids {sorted(ids)}, "
                             f"got {a['envs']!r}")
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


ENV_KEYS = {"id", "kwargs", "algorithms", "oracles"}


def _read_envs(raw_envs: list, path: str) -> list[dict]:
    """The envs entries: ids, kwargs with a valid control, and optionally the
    algorithms (by name) that alone train on the variant and the oracles its evaluation
    runs instead of ``evaluation.oracles`` (e.g. the geometric oracle on obstacle ids;
    the first oracle in the variant's control is its report's reference)."""
    from baselines import ORACLE_METHODS

    envs = []
    for e in raw_envs:
        e = {"id": e} if isinstance(e, str) else dict(e)
        _unknown(set(e), ENV_KEYS, f"{path}: envs entry {e}")
        for key, valid in (("algorithms", None), ("oracles", ORACLE_METHODS)):
            v = e.get(key)
            if v is not None and not (isinstance(v, list) and v and all(isinstance(x, str) for x in v)
                                      and (valid is None or set(v) <= set(valid))):
                raise ValueError(f"{path}: envs entry {e.get('id')}: {key} must be a non-empty list of "
                                 f"{'oracle methods from ' + str(list(valid)) if valid else 'algorithm names'}, "
                                 f"got {v!r}")
        _check_env_id(e.get("id"), path)
        if not isinstance(e.get("kwargs") or {}, dict):
            raise ValueError(f"{path}: envs entry {e['id']}: kwargs must be a mapping, got {e['kwargs']!r}")
        kwargs = dict(e.get("kwargs") or {})
        from agents.config import CONTROLS, OBS_FORMATS
        if kwargs.get("control", "mode") not in CONTROLS:
            raise ValueError(f"{path}: envs entry {e['id']}: control={kwargs['control']!r} is not valid; choose one "
                             f"of {list(CONTROLS)}")
        if kwargs.get("obs_format", "flat") not in OBS_FORMATS:
            raise ValueError(f"{path}: envs entry {e['id']}: obs_format={kwargs['obs_format']!r} is not valid; "
                             f"choose one of {list(OBS_FORMATS)}")
        envs.append({"id": str(e["id"]), "kwargs": kwargs, "algorithms": e.get("algorithms"),
                     "oracles": e.get("oracles")})
    return envs


def _read_algorithms(raw_algos: list, envs: list[dict], path: str) -> list[dict]:
    """The algorithms entries: trainer, timesteps, controls, hyperparameters, guidance."""
    algos = []
    for a in raw_algos:
        a = {"name": a, "trainer": a} if isinstance(a, str) else dict(a)
        _unknown(set(a), ALGO_KEYS, f"{path}: algorithms entry {a.get('name')}")
        a.setdefault("trainer", a.get("name"))
        if a["trainer"] not in TRAINERS:
            raise ValueError(f"{path}: trainer {a['trainer']!r} is not valid; choose one of {list(TRAINERS)}")
        _check_bc(a, path)
        steps = a.get("timesteps")
        if isinstance(steps, dict):
            unknown_ids = sorted(set(steps) - {e["id"] for e in envs})
            if unknown_ids:
                raise ValueError(f"{path}: {a['name']}: timesteps for {unknown_ids}, which are not among the envs")
        for v in (steps.values() if isinstance(steps, dict) else [steps]):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise ValueError(f"{path}: {a['name']}: timesteps must be an int >= 1 or a mapping env id -> int, "
                                 f"got {v!r}")
        own = _default_controls(a, path)
        a["controls"] = list(a.get("controls") or own)
        from agents.config import CONTROLS
        bad = [c for c in a["controls"] if c not in CONTROLS]
        if bad:
            raise ValueError(f"{path}: {a['name']}: controls {bad} are not valid; choose from {list(CONTROLS)}")
        a["obs_formats"] = list(a.get("obs_formats") or ["flat"])
        if not set(a["obs_formats"]) <= {"flat", "goal"} or ("goal" in a["obs_formats"]
                                                             and a["trainer"] not in ("sac", "td3")):
            raise ValueError(f"{path}: {a['name']}: obs_formats {a['obs_formats']} are not valid: 'flat', and 'goal' "
                             f"for the sac and td3 trainers (HER)")
        if not isinstance(a.get("train") or {}, dict):
            raise ValueError(f"{path}: {a['name']}: train must be a mapping of TrainConfig fields (over the sweep's "
                             f"train), got {a['train']!r}")
        if not isinstance(a.get("hyperparams") or {}, dict):
            raise ValueError(f"{path}: {a['name']}: hyperparams must be a mapping of the algorithm's arguments")
        if a.get("conf_file") is not None:
            a["conf_file"] = _conf_file(a, path)
        keep_best = (a.get("train") or {}).get("keep_best", False)
        if not isinstance(keep_best, bool) or (keep_best and a["trainer"] in ("bc", "offline")):
            raise ValueError(f"{path}: {a['name']}: train.keep_best is true or false, for the ppo, ppo_bc, sac and "
                             f"td3 trainers (TrainConfig.keep_best), got {keep_best!r}")
        if a.get("guidance") is not None:
            from agents.guidance import GuidanceConfig
            if a["trainer"] != "ppo" or not isinstance(a["guidance"], dict):
                raise ValueError(f"{path}: {a['name']}: guidance is a mapping of GuidanceConfig fields, for the ppo "
                                 f"trainer only")
            GuidanceConfig.from_dict(a["guidance"])
        if a["trainer"] in CLONING and a["controls"] != own:
            raise ValueError(f"{path}: {a['name']}: the {a['trainer']} trainer clones the {_expert(a, path)} oracle, "
                             f"which acts in {own[0]} control; its controls can only be {own}")
        if a["trainer"] == "offline" and a["controls"] != own:
            raise ValueError(f"{path}: {a['name']}: dataset {a['offline']['dataset']!r} acts in {own[0]} control; "
                             f"its controls can only be {own}")
        algos.append(a)
    return algos


def _conf_file(a: dict, path: str) -> str:
    """An algorithm's own rl-zoo hyperparameter file: a path, or the name of a shipped
    file in agents/hyperparams/ (absolute, so that every Ray worker reads the same)."""
    from agents.config import HYPERPARAMS_DIR

    name = a["conf_file"]
    # not ppo_bc: its clone is made in ppo.yml's interface
    if a["trainer"] not in ("ppo", *OFF_POLICY) or not isinstance(name, str):
        raise ValueError(f"{path}: {a['name']}: conf_file is the path (or agents/hyperparams/ name) of an rl-zoo "
                         f"file, for the ppo, sac and td3 trainers")
    for candidate in (name, os.path.join(HYPERPARAMS_DIR, name)):
        if os.path.isfile(candidate):
            return os.path.abspath(candidate)
    raise ValueError(f"{path}: {a['name']}: conf_file {name!r} is neither a file nor one of agents/hyperparams/ "
                     f"{sorted(os.listdir(HYPERPARAMS_DIR))}")


def _default_controls(a: dict, path: str) -> list[str]:
    """A clone acts in its expert's control, an offline trainer in its dataset's control."""
    if a["trainer"] in CLONING:
        from baselines import ORACLE_CONTROL
        return [ORACLE_CONTROL[_expert(a, path)]]
    if a.get("bc"):
        raise ValueError(f"{path}: {a['name']}: bc settings are for the cloning trainers {list(CLONING)} only")
    if a["trainer"] == "offline":
        return [_read_offline(a, path)]
    if a.get("offline") is not None:
        raise ValueError(f"{path}: {a['name']}: offline settings are for the offline trainer only")
    return ["mode", "torque"]


def _check_bc(a: dict, path: str) -> None:
    """A cloning trainer's ``bc`` mapping: known keys, counts (demos, epochs >= 1;
    dagger rounds >= 0) and a boolean replan."""
    bc = a.get("bc") or {}
    if not isinstance(bc, dict):
        raise ValueError(f"{path}: {a['name']}: bc must be a mapping with keys {sorted(BC_KEYS)}, got {bc!r}")
    _unknown(set(bc), BC_KEYS, f"{path}: bc of {a['name']}")
    for key in ("demos", "dagger", "dagger_episodes", "epochs", "refit_epochs"):
        v = bc.get(key, BC_DEFAULTS[key])
        low = 0 if key == "dagger" else 1
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            raise ValueError(f"{path}: {a['name']}: bc.{key} must be an int >= {low}, got {v!r}")
    if not isinstance(bc.get("replan", False), bool):
        raise ValueError(f"{path}: {a['name']}: bc.replan must be true or false, got {bc['replan']!r}")


def _expert(a: dict, path: str) -> str:
    """A cloning trainer's expert oracle (``bc.expert``), checked."""
    from baselines import ORACLE_METHODS

    expert = (a.get("bc") or {}).get("expert", BC_DEFAULTS["expert"])
    if expert not in ORACLE_METHODS:
        raise ValueError(f"{path}: {a['name']}: bc.expert={expert!r} is not valid; choose one of {list(ORACLE_METHODS)}")
    return expert


def _read_offline(a: dict, path: str) -> str:
    """Check an offline trainer's ``offline`` mapping (algo and dataset name, e.g.
    ``{algo: bc, dataset: feedback-expert, steps: 20000}``); returns the dataset's control."""
    from agents.datasets import dataset_control
    from agents.offline import OfflineConfig

    o = a.get("offline")
    if not isinstance(o, dict) or "algo" not in o or "dataset" not in o:
        raise ValueError(f"{path}: {a['name']}: the offline trainer needs offline: {{algo: ..., dataset: ...}} "
                         f"(keys {sorted(OFFLINE_KEYS)})")
    _unknown(set(o), OFFLINE_KEYS, f"{path}: offline of {a['name']}")
    if a.get("timesteps") is not None:
        raise ValueError(f"{path}: {a['name']}: an offline trainer takes offline.steps (gradient steps), not timesteps")
    try:
        control = dataset_control(str(o["dataset"]))
        OfflineConfig(dataset_id="", **_offline_fields(o))
    except (TypeError, ValueError) as err:
        raise ValueError(f"{path}: {a['name']}: {err}") from None
    return control


def _offline_fields(o: dict) -> dict:
    """OfflineConfig's keyword arguments of an ``offline`` mapping (all but the dataset)."""
    out = {k: v for k, v in o.items() if k != "dataset"}
    if "hidden" in out:
        out["hidden"] = tuple(out["hidden"]) if isinstance(out["hidden"], list) else out["hidden"]
    return out


def offline_config(trial: dict) -> Any:
    """The :class:`agents.offline.OfflineConfig` of an offline trial: its dataset in the
    family of the trial's env id, the trial's seed."""
    from agents.datasets import dataset_id
    from agents.offline import OfflineConfig

    o = trial["offline"]
    return OfflineConfig(dataset_id=dataset_id(trial["env_id"], str(o["dataset"])), seed=trial["seed"],
                         **_offline_fields(o))


def _check_seeds(seeds: Any, where: str) -> None:
    if not (isinstance(seeds, list) and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                            for s in seeds)):
        raise ValueError(f"{where} must be a list of ints >= 0, got {seeds!r}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"{where} {seeds!r} repeat a seed: two trials would write one run directory")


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


def variant_oracles(spec: "SweepSpec", env: dict) -> list[str]:
    """The oracle methods a variant is evaluated with: its own ``oracles``, else the
    evaluation's."""
    return list(env.get("oracles") or spec.evaluation["oracles"])


def _variant(env: dict) -> str:
    """A folder name for an env id with its kwargs (a task variant)."""
    return env["id"] + _suffix(env["kwargs"])


def trial_configs(spec: SweepSpec) -> list[dict]:
    """One dict per training run: envs × algorithms × grid points × seeds."""
    out = []
    for env, algo, point, seed in itertools.product(spec.envs, spec.algorithms, _grid_points(spec),
                                                    sorted({s for a in spec.algorithms for s in (a.get("seeds") or spec.seeds)})):
        if env["kwargs"].get("control", "mode") not in algo["controls"] or \
                env["kwargs"].get("obs_format", "flat") not in algo["obs_formats"]:
            continue
        if seed not in (algo.get("seeds") or spec.seeds) or (algo.get("envs") and env["id"] not in algo["envs"]):
            continue
        if env.get("algorithms") and algo["name"] not in env["algorithms"]:
            continue
        out.append({"root": spec.root, "variant": _variant(env), "env_id": env["id"], "env_kwargs": env["kwargs"],
                    "algo": algo["name"], "trainer": algo["trainer"], "tag": _tag(algo, point, env), "seed": seed,
                    "timesteps": _steps(algo, env), "overrides": {**(algo.get("hyperparams") or {}), **point},
                    "bc": dict(algo.get("bc") or {}), "warmstart_std": float(algo.get("warmstart_std", 0.0)),
                    "critic_warmup": algo.get("critic_warmup"), "no_curriculum": bool(algo.get("no_curriculum",
                                                                                              algo["trainer"] == "ppo_bc")),
                    "guidance": algo.get("guidance"), "offline": dict(algo.get("offline") or {}),
                    "conf_file": algo.get("conf_file"), "train": {**spec.train, **(algo.get("train") or {})}})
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
        cfg = TrainConfig(env_id=trial["env_id"], algo=trial["trainer"] if trial["trainer"] in OFF_POLICY else "ppo",
                          guidance=trial.get("guidance"), env_kwargs=dict(trial["env_kwargs"]), seed=trial["seed"],
                          timesteps=timesteps or trial["timesteps"], out=os.path.join(trial["root"], "runs"),
                          tag=trial["tag"], overrides={} if resume else dict(trial["overrides"]), resume=resume,
                          conf_file=trial.get("conf_file"),
                          no_curriculum=trial["no_curriculum"], warmstart_std=trial["warmstart_std"],
                          progress_bar=False, **extra)
    except TypeError as err:
        raise ValueError(f"train: {err} (valid: the fields of agents.train.TrainConfig)") from None
    if not resume:
        cfg.check()
    return cfg


# --------------------------------------------------------------- the trials
