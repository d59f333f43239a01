#!/usr/bin/env python
"""Train PPO (stable-baselines3, CPU) on an lm_envs task.

    python scripts/train_ppo.py --env LMRobot-R1-v0 --timesteps 2000000 --seed 0
    python scripts/train_ppo.py --env LMRobot-R1-v0 --seed 0 --resume
    python scripts/train_ppo.py --env LMRobot-R1-v0 --seed 0 --bc-warmstart runs/bc/R1/policy.zip
    python scripts/train_ppo.py --env LMRobot-R3-v0 --seed 0 --bc-warmstart runs/bc_m5/R3/policy.zip \
        --warmstart-std 0.3 --anchor-coef 1.0 --no-curriculum     # KL-anchored to the clone

Run layout (one directory per run):

    runs/<env>/<algo>/seed<k>/
        model.zip  vecnormalize.pkl      final (or Ctrl-C) model and its normalisation
        agent.json                       env id, env_wrapper list and episode limit of the agent
        hyperparams.json                 the PPO arguments it trained with (conf file + --hyperparams)
        best/best_model.zip              best by the eval callback's mean reward
        checkpoints/                     model_<steps>_steps.zip (+ vecnormalize)
        eval/evaluations.npz             EvalCallback log: timesteps, results, successes
        progress.csv  events.*           CSV and TensorBoard logs

Hyperparameters: agents/hyperparams/ppo.yml (rl-zoo format; --conf-file to change).
Evaluation runs on a separate env seeded 10_000 + seed and reports the success rate
(info["is_success"]). Ctrl-C (SIGINT, also when started in the background, where
the shell would ignore it) and SIGTERM save a usable model and normalisation first.
"""
from __future__ import annotations

import argparse
import copy
import csv
import inspect
import json
import os
import signal
import time

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback, EvalCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import CSVOutputFormat, configure
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import lm_envs  # noqa: F401  (registers the envs)
from agents.config import (DEFAULT_HYPERPARAMS, agent_spec, callbacks_from, episode_limit, load_hyperparams,
                           save_agent_spec, wrapper_fn)

# ------------------------------------------------------------------ arguments
ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
ap.add_argument("--env", default="LMRobot-R1-v0")
ap.add_argument("--timesteps", type=int, default=None, help="default: n_timesteps of the conf file")
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--n-envs", type=int, default=None, help="default: n_envs of the conf file")
ap.add_argument("--out", default="runs", help="root of the run layout")
ap.add_argument("--conf-file", default=DEFAULT_HYPERPARAMS)
ap.add_argument("--resume", action="store_true", help="continue the run in its directory")
ap.add_argument("--bc-warmstart", default=None, help="policy.zip from scripts/train_bc.py")
ap.add_argument("--warmstart-std", type=float, default=0.0,
                help="with --bc-warmstart: raise the clone's action std to at least this. BC fits a narrow "
                     "Gaussian (R3 clone: 0.12), and PPO's Adam steps move its log-probabilities by nats "
                     "(KL 0.1-1 per update even at lr 3e-5; success fell); the mean action is unchanged")
ap.add_argument("--anchor-coef", type=float, default=0.0,
                help="with --bc-warmstart: weight of KL(clone || policy) in PPO's loss (agents.anchored_ppo); "
                     "0 = plain PPO. It keeps the clone's behaviour where the advantages do not pay for a "
                     "change (R3: 3.9 mode switches per episode as the oracle, 10.8 without)")
ap.add_argument("--std-schedule", default=None, metavar="START:END",
                help="set the action std geometrically from START to END over the run instead of learning it "
                     "(agents.callbacks.ActionStdSchedule), e.g. 0.3:0.05")
ap.add_argument("--critic-warmup", type=int, default=50_000,
                help="with --bc-warmstart: env steps during which only the value function learns")
ap.add_argument("--eval-freq", type=int, default=20_000, help="env steps between evaluations")
ap.add_argument("--eval-episodes", type=int, default=20)
ap.add_argument("--checkpoint-freq", type=int, default=100_000)
ap.add_argument("--tag", default="ppo", help="algo directory name, e.g. ppo or ppo_bc")
ap.add_argument("--no-curriculum", action="store_true",
                help="train on the default goal distances from the start (drop GoalCurriculum from the "
                     "conf file's callbacks; e.g. for a warm start from a clone of the full task)")
ap.add_argument("--max-episode-steps", type=int, default=None, help="default: agents.config.RL_EPISODE_STEPS")
ap.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                help="override PPO keyword arguments of the conf file, as rl_zoo3 does, "
                     "e.g. learning_rate:3e-5 target_kl:0.02 (values parsed as YAML)")
args = ap.parse_args()

torch.set_num_threads(1)   # PPO with small MLPs: one thread per process is fastest
hp = load_hyperparams(args.env, args.conf_file)
for item in args.hyperparams:
    key, sep, value = item.partition(":")
    if not sep or not key:
        ap.error(f"--hyperparams takes KEY:VALUE items, got {item!r}")
    valid = set(inspect.signature(PPO.__init__).parameters) - {"self", "policy", "env", "device", "seed", "verbose", "_init_setup_model"}
    if key not in valid:
        ap.error(f"--hyperparams: {key!r} is not a PPO argument; valid: {sorted(valid)}")
    parsed = yaml.safe_load(value)
    if isinstance(parsed, str):      # YAML 1.1 reads 3e-5 (no dot) as a string
        try:
            parsed = float(parsed)
        except ValueError:
            pass
    hp["ppo"][key] = parsed
n_envs = args.n_envs or hp["n_envs"]
timesteps = args.timesteps or hp["n_timesteps"]
if args.resume and args.hyperparams:
    ap.error("--hyperparams applies to new runs; a resumed run keeps the hyperparameters saved in its model.zip")
if args.anchor_coef and not args.bc_warmstart and not args.resume:
    ap.error("--anchor-coef anchors PPO to the clone of --bc-warmstart; give --bc-warmstart")
if args.std_schedule:
    text = args.std_schedule
    try:
        args.std_schedule = [float(v) for v in text.split(":")]
        assert len(args.std_schedule) == 2 and min(args.std_schedule) > 0
    except (ValueError, AssertionError):
        ap.error(f"--std-schedule takes START:END with two positive numbers, e.g. 0.3:0.05; got {text!r}")
if args.anchor_coef < 0:
    ap.error(f"--anchor-coef must be >= 0, got {args.anchor_coef}")
run_dir = os.path.join(args.out, args.env.split(":")[-1], args.tag, f"seed{args.seed}")
os.makedirs(run_dir, exist_ok=True)
save_agent_spec(run_dir, args.env, hp["env_wrapper"],          # how evaluate.py rebuilds the agent's env
                max_episode_steps=args.max_episode_steps or episode_limit(args.env))
# the options a run is started with and --resume restores from its hyperparams.json
RUN_OPTIONS = ("bc_warmstart", "warmstart_std", "anchor_coef", "no_curriculum", "std_schedule")
if args.resume:
    saved = os.path.join(run_dir, "hyperparams.json")
    if os.path.exists(saved):
        with open(saved) as fh:
            saved = json.load(fh)
        for key in RUN_OPTIONS:
            if not getattr(args, key) and saved.get(key) is not None:
                setattr(args, key, saved[key])
    if args.anchor_coef and not args.bc_warmstart:
        ap.error(f"--resume --anchor-coef: {run_dir} has no saved bc_warmstart to anchor to")
if not args.resume:
    with open(os.path.join(run_dir, "hyperparams.json"), "w") as fh:   # what this run trained with
        json.dump({"ppo": hp["ppo"], "n_envs": n_envs, "conf_file": args.conf_file, "overrides": args.hyperparams,
                   **{key: getattr(args, key) for key in RUN_OPTIONS},
                   "critic_warmup": args.critic_warmup if args.bc_warmstart else 0}, fh, indent=1, default=str)
print(f"run {run_dir}: {timesteps:,} steps, {n_envs} envs, hyperparameters {hp['ppo']}")

# ----------------------------------------------------------------------- envs
# DummyVecEnv: these envs step in ~0.4 ms, so subprocesses cost more than they save
# the episode limit goes to gym.make, inside Monitor (see agents/hyperparams/ppo.yml)
env_kwargs = {"max_episode_steps": args.max_episode_steps or episode_limit(args.env)}
wrap = wrapper_fn(hp["env_wrapper"]) if hp["env_wrapper"] else None
env = make_vec_env(args.env, n_envs=n_envs, seed=args.seed, vec_env_cls=DummyVecEnv,
                   env_kwargs=env_kwargs, wrapper_class=wrap)
eval_env = make_vec_env(args.env, n_envs=1, seed=10_000 + args.seed, vec_env_cls=DummyVecEnv,
                        env_kwargs=env_kwargs, wrapper_class=wrap)
vecnorm_path = os.path.join(run_dir, "vecnormalize.pkl")
if hp["normalize"]:
    if args.resume and os.path.exists(vecnorm_path):
        env = VecNormalize.load(vecnorm_path, env)
    elif args.bc_warmstart:
        from agents.bc import load_obs_rms
        env = VecNormalize(env, gamma=hp["ppo"].get("gamma", 0.99))
        env.obs_rms = load_obs_rms(args.bc_warmstart, frozen=True)   # the cloned policy's inputs, kept fixed
    else:
        env = VecNormalize(env, gamma=hp["ppo"].get("gamma", 0.99))
    eval_env = VecNormalize(eval_env, training=False, norm_reward=False)   # synced by EvalCallback

# ---------------------------------------------------------------------- model
def warm_start(policy, clone_path: str, std: float) -> None:
    """Load the cloned policy's weights into `policy`, its action std raised to >= `std`."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    clone_wrapper = agent_spec(clone_path).get("env_wrapper") or []
    if clone_wrapper != (hp["env_wrapper"] or []):
        raise SystemExit(f"--bc-warmstart: {clone_path} acts through env_wrapper {clone_wrapper}, "
                         f"this run through {hp['env_wrapper']}; clone with the same --conf-file")
    missing = policy.load_state_dict(ActorCriticPolicy.load(clone_path, device="cpu").state_dict(), strict=False)
    print(f"warm start from {clone_path} (unmatched: {missing})")
    if std > 0:
        with torch.no_grad():
            policy.log_std.clamp_(min=float(np.log(std)))
        print(f"action std raised to >= {std}: {policy.log_std.detach().exp().numpy().round(3)}")


algo = PPO
if args.anchor_coef > 0:
    from agents.anchored_ppo import AnchoredPPO
    algo = AnchoredPPO
model_path = os.path.join(run_dir, "model.zip")
if args.resume:
    if not os.path.exists(model_path):
        raise SystemExit(f"--resume: no {model_path}")
    model = algo.load(model_path, env=env, device="cpu")
    print(f"resumed at {model.num_timesteps:,} steps")
    if args.anchor_coef > 0:       # the anchor is the warm start, rebuilt (it is not saved)
        model.anchor_coef = args.anchor_coef
        anchor = copy.deepcopy(model.policy)
        warm_start(anchor, args.bc_warmstart, args.warmstart_std)
        model.set_anchor(anchor)
        print(f"anchored to the warm start with coefficient {args.anchor_coef} (rebuilt from {args.bc_warmstart})")
else:
    extra_kwargs = {"anchor_coef": args.anchor_coef} if args.anchor_coef > 0 else {}
    model = algo(hp["policy"], env, seed=args.seed, device="cpu", verbose=0, **hp["ppo"], **extra_kwargs)
    if args.bc_warmstart:
        warm_start(model.policy, args.bc_warmstart, args.warmstart_std)
    if args.anchor_coef > 0:
        model.set_anchor()           # a frozen copy of the warm start
        print(f"anchored to the warm start with coefficient {args.anchor_coef}")


class ContinuedCSV(CSVOutputFormat):
    """SB3's CSV log, continuing an existing progress.csv (on --resume) instead of
    truncating it; new columns are added to the old rows as SB3 does."""

    def __init__(self, filename: str):
        old = ""
        if os.path.exists(filename):
            with open(filename) as fh:
                old = fh.read()
        super().__init__(filename)
        if old.strip():
            self.file.write(old if old.endswith("\n") else old + "\n")
            self.file.flush()
            self.keys = next(csv.reader([old.splitlines()[0]]))


logger = configure(run_dir, ["stdout", "tensorboard"])
logger.output_formats.append(ContinuedCSV(os.path.join(run_dir, "progress.csv")) if args.resume
                             else CSVOutputFormat(os.path.join(run_dir, "progress.csv")))
model.set_logger(logger)

# ------------------------------------------------------------------ callbacks
class CriticWarmup(BaseCallback):
    """Freeze the actor (policy net, action net, log_std) for the first `steps` env
    steps of a warm-started run, so that PPO's first updates follow a fitted value
    function instead of a random one (which would undo the cloned policy)."""

    def __init__(self, steps: int):
        super().__init__()
        self.steps, self.frozen = steps, False

    def _actor_params(self):
        p = self.model.policy
        return [*p.mlp_extractor.policy_net.parameters(), *p.action_net.parameters(), p.log_std]

    def _set(self, frozen: bool) -> None:
        for param in self._actor_params():
            param.requires_grad_(not frozen)
        if frozen != self.frozen:
            print(f"critic warm-up: actor {'frozen' if frozen else 'released'} at {self.num_timesteps:,} steps")
        self.frozen = frozen

    def _on_training_start(self) -> None:
        self._set(self.num_timesteps < self.steps)

    def _on_rollout_end(self) -> None:
        if self.frozen and self.num_timesteps >= self.steps:
            self._set(False)

    def _on_step(self) -> bool:
        return True


evaluator = EvalCallback(eval_env, n_eval_episodes=args.eval_episodes, eval_freq=max(1, args.eval_freq // n_envs),
                         log_path=os.path.join(run_dir, "eval"), best_model_save_path=os.path.join(run_dir, "best"),
                         deterministic=True, verbose=1)
eval_log = os.path.join(run_dir, "eval", "evaluations.npz")
if args.resume and os.path.exists(eval_log):      # continue the learning curve, do not restart it
    old = np.load(eval_log)
    evaluator.evaluations_timesteps = list(old["timesteps"])
    evaluator.evaluations_results = [list(r) for r in old["results"]]
    evaluator.evaluations_length = [list(r) for r in old["ep_lengths"]]
    if "successes" in old:
        evaluator.evaluations_successes = [list(r) for r in old["successes"]]
    evaluator.best_mean_reward = float(np.max(np.mean(old["results"], axis=1)))
callbacks = [
    evaluator,
    CheckpointCallback(save_freq=max(1, args.checkpoint_freq // n_envs),
                       save_path=os.path.join(run_dir, "checkpoints"), name_prefix="model",
                       save_vecnormalize=True),
]
extra = callbacks_from(hp["callback"])           # e.g. agents.callbacks.GoalCurriculum (ppo.yml)
if args.no_curriculum:
    from agents.callbacks import GoalCurriculum
    extra = [cb for cb in extra if not isinstance(cb, GoalCurriculum)]
callbacks += extra
if args.bc_warmstart and args.critic_warmup > 0:
    callbacks.append(CriticWarmup(args.critic_warmup))
if args.std_schedule:                             # after CriticWarmup: it keeps log_std out of the updates
    from agents.callbacks import ActionStdSchedule
    callbacks.append(ActionStdSchedule(*args.std_schedule))


def save() -> None:
    model.save(model_path)
    if isinstance(env, VecNormalize):
        env.save(vecnorm_path)
    print(f"saved {model_path} at {model.num_timesteps:,} steps")


# ----------------------------------------------------------------------- train
def _interrupt(signum, frame):
    raise KeyboardInterrupt


signal.signal(signal.SIGINT, signal.default_int_handler)   # background jobs inherit SIG_IGN
signal.signal(signal.SIGTERM, _interrupt)
t0 = time.time()
start_steps = model.num_timesteps
try:
    model.learn(total_timesteps=timesteps, callback=callbacks, progress_bar=True,
                reset_num_timesteps=not args.resume)
except KeyboardInterrupt:
    print("interrupted: saving a usable checkpoint")
finally:
    save()
    wall = time.time() - t0
    done = model.num_timesteps - start_steps
    print(f"wall time {wall:.0f} s for {done:,} steps ({done / max(wall, 1e-9):,.0f} steps/s)")
