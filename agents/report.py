"""The evaluation report: Markdown tables, the per-episode CSV and the plots.

``groups`` maps a table row (a policy; for learned agents the group of its training
seeds) to one list of :class:`agents.evaluation.Episode` per training seed, all on
the same seeded tasks. The first oracle row is the reference for time-to-goal and
the oracle-normalised score.
"""
from __future__ import annotations

import csv
import os
from typing import Iterable

import numpy as np

from agents.evaluation import Episode, oracle_normalised, stratified_bootstrap_ci, summarise

Groups = dict[str, list[list[Episode]]]


def _rate(eps: Iterable[Episode]) -> float:
    return float(np.mean([e.success for e in eps]))


def results_table(groups: Groups, obstacles: bool = False) -> str:
    """Success IQM over training seeds with a 95 % stratified-bootstrap CI, the same
    for the oracle-normalised score, and the episode metrics (``obstacles``: also
    robot-obstacle collision steps per episode and the share of episodes without
    any); then success by goal direction (a learner that learned one way only shows
    there)."""
    oracle_name = next((g for g in groups if g.startswith("oracle")), None)
    oracle_eps = groups[oracle_name][0] if oracle_name else None
    oracle_rate = _rate(oracle_eps) if oracle_eps is not None else float("nan")
    random_rate = _rate(groups["random"][0]) if "random" in groups else 0.0
    lines = ["| policy | seeds | success IQM [95 % CI] | oracle-normalised IQM [95 % CI] | final distance [m] | "
             "time-to-goal [s] | time / oracle | mode switches | slip events | effort |"
             + (" collision steps / ep | collision-free episodes |" if obstacles else ""),
             "|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if obstacles else "")]
    for g, per_seed in groups.items():
        rates = np.array([[_rate(eps)] for eps in per_seed])
        point, lo, hi = stratified_bootstrap_ci(rates)
        s = summarise([e for eps in per_seed for e in eps])
        ratio, norm = "–", "–"
        if oracle_eps is not None:
            r = time_ratios(per_seed, oracle_eps)
            ratio = f"{np.mean(r):.2f}" if r else "–"
            if oracle_rate > random_rate:
                n_point, n_lo, n_hi = stratified_bootstrap_ci(oracle_normalised(rates, oracle_rate, random_rate))
                norm = f"{n_point:.2f} [{n_lo:.2f}, {n_hi:.2f}]"
        lines.append(f"| {g} | {len(per_seed)} | {100 * point:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | {norm} | "
                     f"{s['final_distance']:.3f} | {s['time_to_goal']:.1f} | {ratio} | {s['switches']:.1f} | "
                     f"{s['slip_events']:.2f} | {s['effort']:.3f} |"
                     + (f" {s['collisions']:.1f} | {100 * s['collision_free']:.0f} % |" if obstacles else ""))
    table = "\n".join(lines)
    if oracle_eps is not None:
        table += (f"\n\noracle-normalised: (success - random) / (oracle - random), per training seed, with "
                  f"{oracle_name} = {100 * oracle_rate:.0f} % and random = {100 * random_rate:.0f} %"
                  + ("" if "random" in groups else " (not evaluated here: taken as 0)") + ".")
    dirs = ["| policy | success, goal direction + | success, goal direction − |", "|---|---|---|"]
    for g, per_seed in groups.items():
        eps = [e for s_ in per_seed for e in s_]
        cell = []
        for sign in (1, -1):
            ok = [e.success for e in eps if e.goal_direction == sign]
            cell.append(f"{100 * np.mean(ok):.1f} % ({len(ok)} episodes)" if ok else "–")
        dirs.append(f"| {g} | {cell[0]} | {cell[1]} |")
    return table + "\n\nBy goal direction (sign of the summed initial slider error):\n\n" + "\n".join(dirs)


def time_ratios(per_seed: list[list[Episode]], reference: list[Episode]) -> list[float]:
    """Time-to-goal relative to the reference on the tasks both solved."""
    return [a.time / o.time for eps in per_seed for a, o in zip(eps, reference) if a.success and o.success]


def write_csv(groups: Groups, path: str) -> None:
    rows = [e.row() for per_seed in groups.values() for eps in per_seed for e in eps]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def write_plots(groups: Groups, out: str, run_dirs: dict[str, list[str]] | None = None) -> list[str]:
    """Success vs goal distance, time relative to the first oracle, and the learning
    curves of training runs (their eval/evaluations.npz) as PNG; returns the paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    bins = np.linspace(0, max(e.goal_distance for ps in groups.values() for eps in ps for e in eps) + 1e-9, 6)
    centers = 0.5 * (bins[1:] + bins[:-1])
    for g, per_seed in groups.items():
        eps = [e for s_ in per_seed for e in s_]
        d = np.array([e.goal_distance for e in eps])
        ok = np.array([e.success for e in eps])
        idx = np.digitize(d, bins) - 1
        ax.plot(centers, [ok[idx == i].mean() if np.any(idx == i) else np.nan for i in range(len(centers))],
                marker="o", label=g)
    ax.set_xlabel("initial goal distance [m]"), ax.set_ylabel("success rate"), ax.legend()
    paths.append(_save(fig, out, "success_vs_goal_distance.png"))
    oracle_name = next((g for g in groups if g.startswith("oracle")), None)
    if oracle_name:
        fig, ax = plt.subplots(figsize=(6, 4))
        for g, per_seed in groups.items():
            r = time_ratios(per_seed, groups[oracle_name][0])
            if r and g != oracle_name:
                ax.hist(r, bins=20, alpha=0.5, label=g)
        ax.set_xlabel(f"time-to-goal / {oracle_name}"), ax.legend()
        paths.append(_save(fig, out, "time_relative_to_oracle.png"))
    for g, dirs in (run_dirs or {}).items():
        curves = [(os.path.basename(d), c) for d in dirs if (c := _eval_curve(d)) is not None]
        if not curves:                       # no evaluations during training (clones, offline agents)
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        for name, (steps, success) in curves:
            ax.plot(steps, success, label=name)
        ax.set_xlabel("timesteps"), ax.set_ylabel("eval success rate"), ax.legend()
        paths.append(_save(fig, out, f"learning_curves_{g.replace(':', '_').replace('/', '_')}.png"))
    return paths


def _eval_curve(run_dir: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(timesteps, mean success) of a training run's periodic evaluations, if it has any."""
    f = os.path.join(run_dir, "eval", "evaluations.npz")
    if not os.path.exists(f):
        return None
    with np.load(f) as data:
        if "successes" not in data or not len(data["successes"]):
            return None
        return np.asarray(data["timesteps"]), np.asarray(data["successes"]).mean(axis=1)


def _save(fig, out: str, name: str) -> str:
    import matplotlib.pyplot as plt

    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def label_frames(frames: list[np.ndarray], label: str) -> list[np.ndarray]:
    """The frames with ``label`` written in a bar above them (which panel is which)."""
    from lm_envs.extras import require

    Image = require("PIL.Image", "video", "labelling frames")
    ImageDraw = require("PIL.ImageDraw", "video", "labelling frames")
    ImageFont = require("PIL.ImageFont", "video", "labelling frames")
    try:
        font = ImageFont.load_default(size=20)
    except TypeError:                    # Pillow < 10.1: the small bitmap font
        font = ImageFont.load_default()
    out = []
    for f in frames:
        bar = Image.new("RGB", (f.shape[1], 32), (255, 255, 255))
        ImageDraw.Draw(bar).text((10, 5), label, fill=(0, 0, 0), font=font)
        out.append(np.concatenate([np.asarray(bar), f[..., :3]], axis=0))
    return out


def side_by_side_gif(clips: list[list[np.ndarray]], path: str, stride: int = 2, duration: float = 0.2) -> None:
    """One GIF with the clips next to each other (shorter clips hold their last frame).
    One palette for all frames, from the first, middle and last: the scenes' flat
    colours fit it, and a fixed palette encodes ~8x faster than one per frame."""
    from lm_envs.extras import require

    image = require("PIL.Image", "video", "writing a GIF")
    clips = [c for c in clips if c]
    n = max(len(c) for c in clips)
    frames = [np.concatenate([c[min(i, len(c) - 1)] for c in clips], axis=1) for i in range(0, n, stride)]
    sample = image.fromarray(np.concatenate([frames[0], frames[len(frames) // 2], frames[-1]], axis=0))
    palette = sample.quantize(colors=256, method=image.Quantize.MEDIANCUT)
    gif = [image.fromarray(f).quantize(palette=palette, dither=image.Dither.NONE) for f in frames]
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    gif[0].save(path, save_all=True, append_images=gif[1:], duration=round(1000 * duration), loop=0)


def read_episodes(path: str) -> dict[str, list[Episode]]:
    """The episodes of an ``episodes.csv`` (:func:`write_csv`) by policy name; a name's
    first row per task seed (the deterministic run where sampled rows share the name)."""
    out: dict[str, dict[int, Episode]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            ep = Episode(row["policy"], int(row["seed"]), row["success"] == "True", float(row["distance"]),
                         float(row["time"]), int(row["steps"]), int(row["switches"]), int(row["slip_events"]),
                         float(row["effort"]), float(row["goal_distance"]), int(row.get("goal_direction") or 0),
                         int(row.get("collisions") or 0))
            out.setdefault(ep.policy, {}).setdefault(ep.seed, ep)
    return {name: list(eps.values()) for name, eps in out.items()}


def relative_table(reference: list[Episode], policies: dict[str, list[Episode]], per_seed: bool = False) -> str:
    """Per policy group (a name's part before ':seed', sampled rows apart; each training
    seed its own row if ``per_seed``): success, time-to-goal, time relative to
    ``reference`` on the tasks both solve (the mean of the per-task ratios, tasks
    matched by seed), slip events and mode switches per episode."""
    ref = {e.seed: e for e in reference}
    groups: dict[str, list[Episode]] = {}
    for name, eps in policies.items():
        group = name if per_seed else name.split(":seed")[0] + (" (sampled)" if name.endswith("(sampled)") else "")
        groups.setdefault(group, []).extend(eps)
    lines = ["| policy | episodes | success | time-to-goal [s] | time / reference | slip events / ep | "
             "mode switches / ep |", "|---|---|---|---|---|---|---|"]
    for g, eps in {reference[0].policy: reference, **groups}.items():
        ok = [e for e in eps if e.success]
        ratios = [e.time / ref[e.seed].time for e in ok if e.seed in ref and ref[e.seed].success]
        time_cell = f"{np.mean([e.time for e in ok]):.1f}" if ok else "–"
        ratio_cell = f"{np.mean(ratios):.2f}" if ratios else "–"
        lines.append(f"| {g} | {len(eps)} | {100 * len(ok) / len(eps):.1f} % | {time_cell} | {ratio_cell} | "
                     f"{np.mean([e.slip_events for e in eps]):.2f} | {np.mean([e.switches for e in eps]):.1f} |")
    return "\n".join(lines)
