#!/usr/bin/env python
"""Configuration-space figures of paper Sec. 3 with obstacles, as PNG.

    python scripts/plot_cspace.py --out docs
    python scripts/plot_cspace.py --out docs --seed 3 --r3-seed 2

Writes to --out:

* ``cspace_foliations.png``: S1 ∩ cl(S0) of R1 in (xi, theta1): the transit leaves
  (xi fixed), the transfer leaves (xi - U(theta1) fixed), the fold band no stroke or
  swing crosses and the edge guards (the paper's Fig. 4 without obstacles).
* ``cspace_obstacle.png``: the C-obstacle of one circle (Fig. 4, 6, 7, 11): where the
  arm on S1 overlaps it, with the closed-form C-obstacle curves of its centre
  (``baselines.geometric.point_cobstacle``) and the robot drawn at two configurations.
* ``cspace_staircase.png``: a planned staircase of transit and transfer leaves over the
  obstacle region of an ``LMRobot-R1-Obstacles-v0`` task, with OMPL's path (Fig. 12).
* ``cspace_r3.png``: the R3 plan of an ``LMRobot-R3-Obstacles-v0`` task in (xi, alpha,
  theta1): the obstacle region is a cylinder along alpha (circles never touch the
  platform), locomotion leaves move xi, manipulation leaves alpha.
"""
from __future__ import annotations

import argparse
import math
import os

import gymnasium as gym
import numpy as np

import lm_envs  # noqa: F401  (registers the envs)
from baselines.geometric import CSpace, GeometricPlanner, leg_samples, point_cobstacle
from lm_envs.extras import require
from lm_envs.robot import Mode, RobotModel
from lm_envs.params import RobotParams

LEG_COLOURS = {Mode.FREE: "tab:gray", Mode.LOCOMOTION: "tab:blue", Mode.MANIPULATION: "tab:red",
               Mode.LOCO_MANIP: "tab:purple"}


def _bands(ax, model: RobotModel) -> None:
    lo, hi = model.fold_limits()
    g = model.params.edge_guard
    ax.axhspan(lo, hi, color="0.85", label="fold band (no stroke, no swing)")
    ax.axhspan(0.0, g, color="0.93", label="edge guard")
    ax.axhspan(math.pi - g, math.pi, color="0.93")


def foliations(model: RobotModel, path: str, plt) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    _bands(ax, model)
    planner = GeometricPlanner(model)
    th = np.linspace(0.01, math.pi - 0.01, 400)
    for c in np.arange(-4.0, 4.01, 0.5):
        for lo, hi in planner.sides:
            t = th[(th >= lo) & (th <= hi)]
            ax.plot(c + np.array([planner.U(v) for v in t]), t, color="tab:blue", lw=0.8)
    for x in np.arange(-2.0, 2.01, 0.25):
        ax.axvline(x, color="tab:gray", lw=0.5, ls=":")
    ax.plot([], [], color="tab:blue", label="transfer leaves (foot fixed on the ground)")
    ax.plot([], [], color="tab:gray", ls=":", label="transit leaves (xi fixed, foot lifted)")
    ax.set(xlim=(-2, 2), ylim=(0, math.pi), xlabel="xi [m]", ylabel="theta1 [rad]",
           title="R1: S1 ∩ cl(S0) and its two foliations")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _region(ax, cs: CSpace, xs: np.ndarray, th: np.ndarray) -> None:
    blocked = cs.obstacle_region(xs[None, :], th[:, None])
    ax.contourf(xs, th, blocked.astype(float), levels=[0.5, 1.5], colors=["tab:orange"], alpha=0.6)
    ax.plot([], [], color="tab:orange", lw=6, alpha=0.6, label="C-obstacle (arm on S1 overlaps a circle)")


def obstacle(model: RobotModel, path: str, plt) -> None:
    circle = (0.2, 0.55, 0.12)
    cs = CSpace(model, [circle])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [1.3, 1]})
    _bands(ax, model)
    xs, th = np.linspace(-2.5, 2.5, 500), np.linspace(0.05, math.pi - 0.05, 400)
    _region(ax, cs, xs, th)
    x1, x2 = point_cobstacle(model, circle[0], circle[1], th)
    ax.plot(x1, th, "k--", lw=1, label="centre's C-obstacle, link 1 (closed form)")
    ax.plot(x2, th, "k:", lw=1, label="centre's C-obstacle, link 2")
    picks = [(-0.6, 0.9), (0.9, 2.2)]
    for xi, t in picks:
        ax.plot(xi, t, "o", color="tab:green")
    ax.set(xlim=(-2.5, 2.5), ylim=(0, math.pi), xlabel="xi [m]", ylabel="theta1 [rad]",
           title=f"C-obstacle of the circle (x, y, r) = {circle}")
    ax.legend(loc="upper right", fontsize=7)
    bx.add_patch(plt.Circle(circle[:2], circle[2], color="tab:orange", alpha=0.6))
    for xi, t in picks:
        ex, ey = model.elbow(xi, t)
        fx, fy = model.foot(xi, t, model.s1_theta2(t))
        bx.plot([xi, ex, fx], [0, ey, fy], "-o", color="tab:green", ms=3)
    bx.axhline(0.0, color="k", lw=0.8)
    bx.set(aspect="equal", xlim=(-2.5, 2.5), ylim=(-0.1, 1.2), xlabel="x [m]", ylabel="y [m]",
           title="the arm at the two marked configurations")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _task_plan(env_id: str, seed: int):
    env = gym.make(env_id)
    env.reset(seed=seed)
    s = env.unwrapped.get_state()
    planner = GeometricPlanner(env.unwrapped.model)
    planner.obstacles = env.unwrapped.obstacles
    start = {k: s[k] for k in ("xi", "alpha", "theta1") if k in s}
    return env.unwrapped.model, planner, planner.plan(start, s["goal"]), s


def staircase(seed: int, path: str, plt) -> None:
    model, planner, plan, s = _task_plan("LMRobot-R1-Obstacles-v0", seed)
    cs = CSpace(model, planner.obstacles)
    fig, ax = plt.subplots(figsize=(8, 4.8))
    _bands(ax, model)
    lo, hi = sorted((s["xi"], s["goal"]["xi"]))
    xs, th = np.linspace(lo - 1.5, hi + 1.5, 500), np.linspace(0.05, math.pi - 0.05, 400)
    _region(ax, cs, xs, th)
    if plan.path:
        p = np.array(plan.path)
        ax.plot(p[:, 0], p[:, 1], "k--", lw=1, label="OMPL path (RRTConnect, simplified)")
    for leg in plan.legs:
        x, _, t = leg_samples(model, leg, 0.02)
        ax.plot(x, t, color=LEG_COLOURS[leg.mode], lw=2.2)
    for mode in (Mode.FREE, Mode.LOCOMOTION):
        ax.plot([], [], color=LEG_COLOURS[mode], lw=2.2, label=("transit" if mode == Mode.FREE else "transfer")
                + f" leaves ({mode.name})")
    ax.plot(s["xi"], s["theta1"], "go", label="start")
    ax.axvline(s["goal"]["xi"], color="tab:green", ls="-.", lw=1, label="goal xi*")
    ax.set(xlim=(xs[0], xs[-1]), ylim=(0, math.pi), xlabel="xi [m]", ylabel="theta1 [rad]",
           title=f"R1 obstacle task (seed {seed}): {len(plan.legs)} leaves, {plan.mode_switches} mode switches, "
                 f"planned in {1e3 * plan.plan_time:.0f} ms")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def r3(seed: int, path: str, plt) -> None:
    model, planner, plan, s = _task_plan("LMRobot-R3-Obstacles-v0", seed)
    cs = CSpace(model, planner.obstacles)
    fig = plt.figure(figsize=(7.5, 6))
    ax = fig.add_subplot(projection="3d")
    lo, hi = sorted((s["xi"], s["goal"]["xi"]))
    alo, ahi = sorted((s["alpha"], s["goal"]["alpha"]))
    xs, th = np.linspace(lo - 1.0, hi + 1.0, 120), np.linspace(0.3, math.pi - 0.3, 100)
    blocked = cs.obstacle_region(xs[None, :], th[:, None])
    ii, jj = np.nonzero(blocked)
    for a in np.linspace(alo - 0.5, ahi + 0.5, 4):        # the cylinder along alpha
        ax.scatter(xs[jj][::3], np.full(len(jj), a)[::3], th[ii][::3], s=4, color="tab:orange", alpha=0.35, lw=0,
                   depthshade=False)
    for leg in plan.legs:
        x, a, t = leg_samples(model, leg, 0.02)
        ax.plot(x, a, t, color=LEG_COLOURS[leg.mode], lw=2)
    for mode in (Mode.FREE, Mode.LOCOMOTION, Mode.MANIPULATION):
        ax.plot([], [], [], color=LEG_COLOURS[mode], lw=2, label=mode.name)
    ax.scatter([s["xi"]], [s["alpha"]], [s["theta1"]], color="tab:green", s=30, label="start")
    ax.set(xlabel="xi [m]", ylabel="alpha [m]", zlabel="theta1 [rad]",
           title=f"R3 obstacle task (seed {seed}): {len(plan.legs)} leaves in (xi, alpha, theta1)")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="docs")
    ap.add_argument("--seed", type=int, default=3, help="the LMRobot-R1-Obstacles-v0 task of the staircase figure")
    ap.add_argument("--r3-seed", type=int, default=2, help="the LMRobot-R3-Obstacles-v0 task of the R3 figure")
    args = ap.parse_args()
    matplotlib = require("matplotlib", "train", "plotting")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(args.out, exist_ok=True)
    model = RobotModel("R1", RobotParams())
    for name, draw in (("cspace_foliations.png", lambda p: foliations(model, p, plt)),
                       ("cspace_obstacle.png", lambda p: obstacle(model, p, plt)),
                       ("cspace_staircase.png", lambda p: staircase(args.seed, p, plt)),
                       ("cspace_r3.png", lambda p: r3(args.r3_seed, p, plt))):
        path = os.path.join(args.out, name)
        draw(path)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
