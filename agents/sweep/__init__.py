"""Benchmark sweeps on Ray Tune: robots × algorithms × seeds × task variants, then one
evaluation of everything next to the oracles and one aggregated report.

A sweep file (YAML)::

    name: smoke                     # the output folder is <out>/<name> (default out: sweeps_out)
    envs:                           # env ids with gym.make kwargs (a task variant per entry)
      - {id: LMRobot-R1-v0}
      - {id: LMRobot-R1-v0, kwargs: {control: torque}}
      - {id: LMRobot-R1-Obstacles-v0, algorithms: [bc-geo],      # only these algorithms train on it;
         oracles: [geometric, stroke]}                           # its oracles (the first is the reference)
    algorithms:                     # trainers: ppo (scratch), ppo_bc (PPO from a BC clone), bc, sac, td3, offline
      - {name: ppo, trainer: ppo, timesteps: 400000}             # controls: [mode, torque] (default)
      - {name: ppo_bc, trainer: ppo_bc, timesteps: 200000, hyperparams: {learning_rate: 1.0e-4},
         bc: {demos: 200, dagger: 4}, warmstart_std: 0.3}        # cloning trainers act in bc.expert's control
      - {name: ppo-best, trainer: ppo,                           # its own TrainConfig fields over the sweep's
         train: {keep_best: true, eval_episodes: 50}}            # train: here the policy of the best evaluation
      - {name: bc-dynamic, trainer: bc, bc: {expert: dynamic, demos: 1000, dagger: 0}}   # torque control
      - {name: sac, trainer: sac, timesteps: 300000}             # agents/hyperparams/sac.yml
      - {name: sac_her, trainer: sac, obs_formats: [goal]}       # HER on envs with kwargs {obs_format: goal}
      - {name: ppo-room, trainer: ppo, conf_file: ppo_obstacles.yml}   # its own rl-zoo file (ppo, sac, td3; a path, or a
                                                                 # name in agents/hyperparams/)
      - {name: iql-expert, trainer: offline,                     # d3rlpy (agents.offline) on the env's
         offline: {algo: iql, dataset: feedback-expert, steps: 20000}}   # dataset lm_envs/<robot>/<dataset>-v0,
                                                                 # in the dataset's control
    seeds: [0, 1, 2, 3, 4]
    train: {eval_freq: 20000, eval_episodes: 20, n_envs: 8}    # TrainConfig fields for every trial
    search:                         # optional, over PPO keyword arguments
      grid: {learning_rate: [3.0e-4, 1.0e-4]}                  # every point x every trial
      # or: optuna: {num_samples: 8, space: {learning_rate: [loguniform, 1.0e-5, 1.0e-3]}}
    evaluation: {oracles: [stroke], random: true, tasks: 100, task_set: 0}
    resources: {cpu: 1}             # per trial

Each training run is one Ray Tune trial (``tune.with_resources``) running
:func:`agents.train.train` (or the cloning recipe), writing the same run layout as
``scripts/train_ppo.py`` under ``<sweep>/runs`` and reporting its learning progress
with ``tune.report`` from a training callback. A finished trial leaves ``trial.json``
in its run directory and is skipped when the sweep runs again; an interrupted one
resumes from its run directory (``model.zip`` or its newest checkpoint; an offline
trial starts again). Evaluation
runs as Ray tasks on the same seeded tasks for every policy; the report
(:mod:`agents.report`) goes to ``<sweep>/report.md``, per variant tables, CSVs and
plots under ``<sweep>/report/``, and ``<sweep>/summary.csv``.
"""
from __future__ import annotations

from agents.sweep.report import write_sweep_report
from agents.sweep.runner import (SweepResult, evaluate_spec, evaluation_jobs, init_local_ray, run_sweep, run_trial,
                                 tune_report_callback)
from agents.sweep.spec import (ALGO_KEYS, BC_DEFAULTS, BC_KEYS, CLONING, DONE_FILE, EVAL_KEYS, OFFLINE_KEYS, OPTUNA_KEYS,
                               RESOURCE_KEYS, TOP_KEYS, TRAINERS, SweepSpec, load_sweep, offline_config, run_dir_of,
                               select, train_config, trial_configs)

__all__ = ['ALGO_KEYS', 'BC_DEFAULTS', 'BC_KEYS', 'CLONING', 'DONE_FILE', 'EVAL_KEYS', 'OFFLINE_KEYS', 'OPTUNA_KEYS', 'RESOURCE_KEYS', 'SweepResult', 'SweepSpec', 'TOP_KEYS', 'TRAINERS', 'evaluate_spec', 'evaluation_jobs', 'init_local_ray', 'load_sweep', 'offline_config', 'run_dir_of', 'run_sweep', 'run_trial', 'select', 'train_config', 'trial_configs', 'tune_report_callback', 'write_sweep_report']
