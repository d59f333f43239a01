#!/usr/bin/env python
"""Render the picture of each robot committed under docs/ (docs/r1.png, r2.png, r3.png).

    python scripts/render_robots.py [--out docs]
"""
from __future__ import annotations

import argparse
import os

import gymnasium as gym
import imageio.v2 as imageio

import lm_envs  # noqa: F401
from lm_envs import Mode

SCENES = {
    "R1": ({"start": {"xi": 0.0, "theta1": 1.0}, "goal": {"xi": 1.5}}, Mode.LOCOMOTION, 0.15),
    "R2": ({"start": {"alpha": 0.0, "theta1": 2.0}, "goal": {"alpha": -1.2}}, Mode.MANIPULATION, 0.15),
    "R3": ({"start": {"xi": 0.0, "alpha": 0.0, "theta1": 0.9}, "goal": {"xi": 1.0, "alpha": -1.5}},
           Mode.MANIPULATION, 0.15),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for robot, (options, mode, u1) in SCENES.items():
        env = gym.make(f"LMRobot-{robot}-v0", render_mode="rgb_array")
        env.reset(seed=0, options=options)
        for _ in range(15):
            env.step(env.unwrapped.encode_action(mode, (u1, 0.0)))
        path = os.path.join(args.out, f"{robot.lower()}.png")
        imageio.imwrite(path, env.render())
        env.close()
        print("wrote", path)


if __name__ == "__main__":
    main()
