#!/usr/bin/env python
"""Draw a time-optimal contact stroke (baselines.dynamics.rest_to_rest) as PNG: the
phase plane (s, s_dot) with the full-acceleration and full-deceleration curves and
their switch, and the joint torques over time.

    python scripts/plot_profile.py --robot R1 --s0 0.4 --s1 1.8 --out docs/profile_r1.png
    python scripts/plot_profile.py --robot R3 --mode LOCO_MANIP --s0 -1.8 --s1 -0.4 --model env
"""
from __future__ import annotations

import argparse

from baselines.dynamics import MODELS, rest_to_rest
from lm_envs.extras import require


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robot", default="R1", choices=["R1", "R2", "R3"])
    ap.add_argument("--mode", default=None, help="contact mode (required for R3)")
    ap.add_argument("--s0", type=float, default=0.4, help="start: shoulder relative to the contact point [m]")
    ap.add_argument("--s1", type=float, default=1.8, help="end [m], on the same side of the fold")
    ap.add_argument("--model", default="paper", choices=list(MODELS))
    ap.add_argument("--out", default="docs/profile.png")
    args = ap.parse_args()
    try:
        pr = rest_to_rest(args.robot, args.s0, args.s1, args.mode, model=args.model)
    except ValueError as err:
        ap.error(str(err))
    require("matplotlib", "train", "plotting")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4))
    ax.plot(pr.s, pr.accel_curve, "--", color="tab:green", label="full acceleration from rest at s0")
    ax.plot(pr.s, pr.decel_curve, "--", color="tab:red", label="full deceleration into rest at s1")
    ax.plot(pr.s, pr.s_dot, color="black", lw=2, label=f"time-optimal stroke ({pr.duration:.2f} s)")
    ax.axvline(pr.switch, color="gray", lw=0.8)
    ax.annotate(f"switch s = {pr.switch:.3f} m", (pr.switch, max(abs(pr.s_dot))), textcoords="offset points",
                xytext=(4, 4))
    ax.set_xlabel("s: shoulder relative to the contact point [m]"), ax.set_ylabel("ds/dt [m/s]")
    ax.set_title(f"{pr.robot} {pr.mode.name}, model={pr.model}: phase plane")
    ax.legend(fontsize=8, loc="lower center")
    bx.plot(pr.t, pr.tau[:, 0], label="tau1")
    bx.plot(pr.t, pr.tau[:, 1], label="tau2")
    bx.set_xlabel("t [s]"), bx.set_ylabel("joint torque [N m]"), bx.set_title("torques along the stroke")
    bx.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}: duration {pr.duration:.3f} s, switch at s = {pr.switch:.3f} m")


if __name__ == "__main__":
    main()
