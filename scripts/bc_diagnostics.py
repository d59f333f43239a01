#!/usr/bin/env python
"""Why cloning the oracle is hard here: the measurements quoted in the README.

    python scripts/bc_diagnostics.py [--tasks 20]

0. Command precision: the friction-bounded braking deceleration of the slider
   (RobotModel.max_contact_fx / reduced_mass over theta1 in [0.6, pi - 0.6]) and
   the contact command (fraction of the action range) that brakes from 5 cm out.
1. A memoryless oracle: the stroke oracle re-planning from scratch at every step
   (its executor reset each step), i.e. a function of the observation alone, which
   is what a cloned MLP can represent; and the feedback oracle written to be one
   (make_oracle(markov=True), the expert of scripts/train_bc.py). Success on task
   set 0 per robot.
2. Plain BC (no DAgger) on 200 R1 oracle demonstrations (task seeds 1,000,000 + k)
   after 40 and 200 epochs: closed-loop success on task set 0.
"""
from __future__ import annotations

import argparse
import os
import sys

import gymnasium as gym
import numpy as np
import torch

import lm_envs  # noqa: F401
from agents.bc import NormalisedPolicy, behaviour_clone
from agents.config import episode_limit, load_hyperparams
from agents.evaluation import run_episodes
from baselines import make_oracle
from lm_envs.params import RobotParams
from lm_envs.robot import Mode, RobotModel

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from collect_demos import collect  # noqa: E402
from train_bc import load_pairs  # noqa: E402


class MemorylessOracle:
    """The oracle with its plan state dropped before every action."""

    def __init__(self, oracle):
        self.oracle = oracle

    def reset(self) -> None:
        self.oracle.reset()

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.oracle.reset()
        return self.oracle.predict(observation, state, np.array([True]), deterministic)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", type=int, default=20)
    ap.add_argument("--demos", type=int, default=200)
    args = ap.parse_args()
    torch.set_num_threads(1)
    print("| robot | braking deceleration [m/s^2] | brake command 5 cm out [fraction of range] |\n|---|---|---|")
    for robot, mode in (("R1", Mode.LOCOMOTION), ("R2", Mode.MANIPULATION), ("R3", Mode.LOCOMOTION)):
        m = RobotModel(robot, RobotParams())
        a, u = [], []
        for th1 in np.linspace(0.6, np.pi - 0.6, 25):
            if m.fold_limits()[0] < th1 < m.fold_limits()[1]:
                continue
            a.append(m.max_contact_fx(th1, -1.0) / m.reduced_mass(mode))
            u.append(np.sqrt(2.0 * a[-1] * 0.05) / m.leaf_rate(th1) / m.params.u_max)
        print(f"| {robot} | {min(a):.3f}-{max(a):.3f} | {min(u):.3f}-{max(u):.3f} |")
    print("\n| robot | oracle | memoryless oracle | markov oracle |\n|---|---|---|---|")
    for robot in ("R1", "R2", "R3"):
        env_id = f"LMRobot-{robot}-v0"

        def make_env(env_id=env_id):
            return gym.make(env_id, max_episode_steps=episode_limit(env_id))
        full = run_episodes(make_env, make_oracle(env_id), "oracle", args.tasks)
        memoryless = run_episodes(make_env, MemorylessOracle(make_oracle(env_id)), "memoryless", args.tasks)
        markov = run_episodes(make_env, make_oracle(env_id, markov=True), "markov", args.tasks)
        print(f"| {robot} | {sum(e.success for e in full)}/{args.tasks} | "
              f"{sum(e.success for e in memoryless)}/{args.tasks} | "
              f"{sum(e.success for e in markov)}/{args.tasks} |", flush=True)

    env_id = "LMRobot-R1-v0"
    env = gym.make(env_id)
    # the README's demonstrations (seeds 1,000,000 + k), under their own dataset id
    collect(env_id, "stroke", args.demos, dataset_id="lm_envs/R1/oracle-diagnostics-v0")
    obs_l, act_l = load_pairs("lm_envs/R1/oracle-diagnostics-v0")
    kwargs = load_hyperparams(env_id)["ppo"].get("policy_kwargs")
    print(f"\nplain BC on {args.demos} R1 demonstrations ({len(obs_l)} pairs)\n| epochs | closed-loop success |\n|---|---|")
    for epochs in (40, 200):
        res = behaviour_clone(obs_l, act_l, env.observation_space, env.action_space,
                              kwargs, epochs=epochs, log_every=0)
        eps = run_episodes(lambda: gym.make(env_id, max_episode_steps=episode_limit(env_id)),
                           NormalisedPolicy(res.policy, res.obs_rms), "bc", args.tasks)
        print(f"| {epochs} | {sum(e.success for e in eps)}/{args.tasks} |", flush=True)


if __name__ == "__main__":
    main()
