#!/usr/bin/env python
"""Train PPO, SAC or TD3 (stable-baselines3, CPU) on an lm_envs task: a command line
over :func:`agents.train.train` (run layout and options: ``agents/train.py``).

    python scripts/train_ppo.py --env LMRobot-R1-v0 --timesteps 400000 --seed 0
    python scripts/train_ppo.py --env LMRobot-R1-v0 --seed 0 --resume --timesteps 200000
    python scripts/train_ppo.py --env LMRobot-R3-v0 --seed 0 --bc-warmstart runs/bc/R3 --warmstart-std 0.3 \
        --no-curriculum --tag ppo_bc
    python scripts/train_ppo.py --env LMRobot-R3-v0 --seed 0 --guide feedback --tag ppo_guided
    python scripts/train_ppo.py --env LMRobot-R1-v0 --algo sac --seed 0

Hyperparameters: agents/hyperparams/<algo>.yml (rl-zoo format; --conf-file to change,
--hyperparams KEY:VALUE to override). Ctrl-C (also in the background) and SIGTERM
save a usable model and normalisation first.
"""
from __future__ import annotations

import argparse
import os
import signal

import lm_envs  # noqa: F401  (registers the envs)
from agents.config import ALGORITHMS
from agents.guidance import GUIDE_METHODS, GuidanceConfig
from agents.train import TrainConfig, parse_overrides, train


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="LMRobot-R1-v0")
    ap.add_argument("--algo", choices=list(ALGORITHMS), default="ppo",
                    help="the stable-baselines3 algorithm (conf file agents/hyperparams/<algo>.yml)")
    ap.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY:VALUE",
                    help="gym.make keyword arguments, e.g. control:torque (values parsed as YAML); "
                         "control picks the conf file's entry")
    ap.add_argument("--timesteps", type=int, default=None, help="default: n_timesteps of the conf file")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-envs", type=int, default=None, help="default: n_envs of the conf file")
    ap.add_argument("--out", default="runs", help="root of the run layout")
    ap.add_argument("--tag", default=None, help="algo directory name, e.g. ppo_bc (default: --algo)")
    ap.add_argument("--conf-file", default=None, help="default: the algorithm's agents/hyperparams/<algo>.yml")
    ap.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                    help="override PPO keyword arguments of the conf file, as rl_zoo3 does, "
                         "e.g. learning_rate:3e-5 target_kl:0.02 (values parsed as YAML)")
    ap.add_argument("--resume", action="store_true", help="continue the run in its directory")
    ap.add_argument("--bc-warmstart", default=None, help="a saved BC agent (scripts/train_bc.py --out)")
    ap.add_argument("--warmstart-std", type=float, default=0.0,
                    help="with --bc-warmstart: raise the clone's action std to at least this")
    ap.add_argument("--critic-warmup", type=int, default=50_000,
                    help="with --bc-warmstart: env steps during which only the value function learns")
    ap.add_argument("--no-curriculum", action="store_true", help="drop GoalCurriculum from the conf file's callbacks")
    ap.add_argument("--keep-best", action="store_true",
                    help="save the policy of the evaluation with the highest success, not the last (early "
                         "stopping on the evaluation env's own tasks; model.zip stays the last state)")
    ap.add_argument("--max-episode-steps", type=int, default=None, help="default: agents.config.RL_EPISODE_STEPS")
    ap.add_argument("--eval-freq", type=int, default=20_000, help="env steps between evaluations")
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--checkpoint-freq", type=int, default=100_000)
    ap.add_argument("--env-backend", choices=["native", "dummy"], default="native",
                    help="native: the batched env of gym.make_vec (default); dummy: SB3 DummyVecEnv")
    ap.add_argument("--env-threads", type=int, choices=[1, 2], default=2 if (os.cpu_count() or 1) >= 2 else 1,
                    help="native backend: threads stepping the batch's physics (default: 2 on a machine with 2 or "
                         "more cores, where it is 3-6 %% faster than 1; use 1 when runs share the cores)")
    ap.add_argument("--guide", choices=list(GUIDE_METHODS), default=None,
                    help="oracle guidance (agents.guidance): the oracle's labels of the mean action's states "
                         "as an auxiliary loss, e.g. feedback (mode control), dynamic (torque control)")
    ap.add_argument("--guide-options", nargs="+", default=[], metavar="KEY:VALUE",
                    help="with --guide: GuidanceConfig fields, e.g. coef:0.5 every:50000 episodes:4")
    args = ap.parse_args()
    try:
        guidance = (GuidanceConfig.from_dict({"oracle": args.guide, **parse_overrides(args.guide_options)})
                    if args.guide else None)
        cfg = TrainConfig(env_id=args.env, algo=args.algo, env_kwargs=parse_overrides(args.env_kwargs), seed=args.seed, timesteps=args.timesteps, n_envs=args.n_envs,
                          out=args.out, tag=args.tag, conf_file=args.conf_file,
                          overrides=parse_overrides(args.hyperparams), resume=args.resume,
                          bc_warmstart=args.bc_warmstart, warmstart_std=args.warmstart_std,
                          critic_warmup=args.critic_warmup, no_curriculum=args.no_curriculum,
                          max_episode_steps=args.max_episode_steps, eval_freq=args.eval_freq,
                          eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq,
                          env_backend=args.env_backend, env_threads=args.env_threads, guidance=guidance,
                          keep_best=args.keep_best)
        cfg.check()
    except ValueError as err:
        ap.error(str(err))
    signal.signal(signal.SIGINT, signal.default_int_handler)   # background jobs inherit SIG_IGN
    train(cfg)


if __name__ == "__main__":
    main()
