"""The sweep's report: every family next to the oracles, per variant and in one summary (agents.sweep)."""
from __future__ import annotations

import glob
import json
import os

import numpy as np

from agents.sweep.spec import DONE_FILE, SweepSpec, _variant, trial_configs


def write_sweep_report(spec: SweepSpec, groups_by_variant: dict, errors: dict[str, str]) -> str:
    """report.md (per variant: the evaluation table; a summary table; failed trials),
    summary.csv, runs.csv (:func:`write_runs_table`), and per variant results.md,
    episodes.csv and plots."""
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
    write_runs_table(root)
    return path


RUN_FIELDS = ("env_id", "tag", "seed", "trainer", "timesteps", "wall_time_min", "steps_per_s", "step_of_2m_goals")


def write_runs_table(root: str) -> str:
    """``<root>/runs.csv``: one row per finished trial under ``<root>/runs``: its wall
    time [min] (the trial's own, from trial.json), env steps per second of training
    (SB3 trainers), and the env step at which the goal curriculum first reached 2 m
    goals (from the run's progress.csv; empty without a curriculum)."""
    import csv

    rows = []
    for done in sorted(glob.glob(os.path.join(root, "runs", "*", "*", "seed*", DONE_FILE))):
        with open(done) as fh:
            record = json.load(fh)
        trial, metrics = record["trial"], record["metrics"]
        wall = float(metrics.get("wall_time_s", float("nan")))
        trained = metrics.get("timesteps_trained")
        rows.append({"env_id": trial["env_id"], "tag": trial["tag"], "seed": trial["seed"], "trainer": trial["trainer"],
                     "timesteps": trial.get("timesteps") or "", "wall_time_min": f"{wall / 60:.1f}",
                     "steps_per_s": f"{trained / wall:.0f}" if trained and wall > 0 else "",
                     "step_of_2m_goals": _step_of_goals(os.path.dirname(done), 2.0)})
    path = os.path.join(root, "runs.csv")
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(RUN_FIELDS))
        w.writeheader()
        w.writerows(rows)
    return path


def _step_of_goals(run_dir: str, distance: float) -> str:
    """The first logged env step at which the run's curriculum allowed goals of ``distance`` [m]."""
    import csv

    path = os.path.join(run_dir, "progress.csv")
    if not os.path.isfile(path):
        return ""
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            goal = row.get("curriculum/goal_max") or ""
            if goal and float(goal) >= distance:
                return row.get("time/total_timesteps", "")
    return ""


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
