# The reference benchmark: every robot in mode and torque control, PPO from scratch and
# from a BC clone of the feedback oracle, 5 seeds; SAC and TD3; offline BC, IQL, TD3+BC
# and CQL on the teachers' datasets, 3 seeds; evaluated on the 100 default tasks
# next to the stroke and feedback oracles and a random policy. Expected cost on a
# 2-core machine: see the README (Sweeps). Run a part with --only, e.g.
#   python scripts/sweep.py sweeps/benchmark.yml --only env=LMRobot-R1-v0 algo=ppo
name: benchmark
envs:
  - {id: LMRobot-R1-v0}
  - {id: LMRobot-R2-v0}
  - {id: LMRobot-R3-v0}
  - {id: LMRobot-R1-v0, kwargs: {control: torque}}
  - {id: LMRobot-R2-v0, kwargs: {control: torque}}
  - {id: LMRobot-R3-v0, kwargs: {control: torque}}
  # torque control with a tenth of the slip penalty in the reward (success, slips and time
  # are measured as in the registered env; the reward weights change nothing else)
  - {id: LMRobot-R1-v0, kwargs: {control: torque, slip_weight: 10.0}, algorithms: [ppo-bc-dynamic]}
  - {id: LMRobot-R2-v0, kwargs: {control: torque, slip_weight: 10.0}, algorithms: [ppo-bc-dynamic]}
  # the goal format (observation, achieved_goal, desired_goal): HER's algorithms only
  - {id: LMRobot-R1-v0, kwargs: {obs_format: goal}}
  - {id: LMRobot-R2-v0, kwargs: {obs_format: goal}}
  - {id: LMRobot-R3-v0, kwargs: {obs_format: goal}}
  # the obstacle ids: only the geometric oracle's clone trains here, evaluated next to
  # the geometric oracle (the reference) and the stroke oracle, which ignores the circles
  - {id: LMRobot-R1-Obstacles-v0, algorithms: [bc-geometric, bc-geometric-800, ppo-room], oracles: [geometric, stroke]}
  - {id: LMRobot-R2-Obstacles-v0, algorithms: [bc-geometric, bc-geometric-800], oracles: [geometric, stroke]}
  - {id: LMRobot-R3-Obstacles-v0, algorithms: [bc-geometric], oracles: [geometric, stroke]}
algorithms:
  # PPO from scratch in the agent interface of ppo.yml (the README's rows)
  - {name: ppo, trainer: ppo, controls: [mode],
     timesteps: {LMRobot-R1-v0: 400000, LMRobot-R2-v0: 400000, LMRobot-R3-v0: 1500000}}
  # PPO in raw torque control (ppo.yml's torque/<id> entries)
  - {name: ppo, trainer: ppo, controls: [torque], timesteps: 1000000}
  # PPO from a DAgger clone of the feedback oracle
  - {name: ppo_bc, trainer: ppo_bc, warmstart_std: 0.3, bc: {demos: 200, dagger: 4, dagger_episodes: 50},
     timesteps: {LMRobot-R1-v0: 200000, LMRobot-R2-v0: 200000, LMRobot-R3-v0: 300000}}
  # the R3 recipe (ppo.yml: the stroke-room channels since 6b93423) on ten training seeds
  # never used before (the README's R3 row)
  - {name: ppo_unseen, trainer: ppo, controls: [mode], envs: [LMRobot-R3-v0], timesteps: 2000000,
     seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109]}
  # BC of the dynamic oracle in torque control (200 of its episodes, no DAgger: its labels
  # off its own trajectory cost success; docs/experiments.md)
  - {name: bc-dynamic, trainer: bc, bc: {expert: dynamic, demos: 200, dagger: 0}, seeds: [0, 1, 2]}
  # BC of the geometric oracle on the obstacle ids (200 of its episodes, ppo.yml's obstacle interface)
  - {name: bc-geometric, trainer: bc, bc: {expert: geometric, demos: 200, dagger: 0}, seeds: [0, 1, 2],
     envs: [LMRobot-R1-Obstacles-v0, LMRobot-R2-Obstacles-v0, LMRobot-R3-Obstacles-v0]}
  # the same from 800 episodes (R1, seed 0: 63 % against 38 % from 200)
  - {name: bc-geometric-800, trainer: bc, bc: {expert: geometric, demos: 800, dagger: 0}, seeds: [0, 1, 2],
     envs: [LMRobot-R1-Obstacles-v0, LMRobot-R2-Obstacles-v0]}
  # PPO on R1-Obstacles with the stroke-room channels (agents/hyperparams/ppo_obstacles.yml),
  # 3M steps (~45 min a seed): one seed of 1.5M solved 77 % against 47 % without the channels
  - {name: ppo-room, trainer: ppo, controls: [mode], conf_file: ppo_obstacles.yml, timesteps: 3000000,
     seeds: [0, 1, 2], envs: [LMRobot-R1-Obstacles-v0]}
  # PPO fine-tuning a BC clone of the dynamic oracle in torque control (the bc-dynamic
  # recipe; the clone's action std raised to 0.1, the executed noise level at which the
  # oracle itself still solved 87 %; PPO's epochs stop at an approximate KL of 0.03:
  # without that bound its updates moved the policy by a KL of 0.06-0.16). Its mean
  # action peaked at 100-200k steps and then fell (R1: 90-100 % of the evaluation env's
  # tasks, then 35 % at 300k): the saved agent is the best evaluation's (keep_best)
  - {name: ppo-bc-dynamic, trainer: ppo_bc, warmstart_std: 0.1, bc: {expert: dynamic, demos: 200, dagger: 0},
     hyperparams: {target_kl: 0.02}, train: {keep_best: true}, timesteps: 300000, seeds: [0, 1, 2],
     envs: [LMRobot-R1-v0, LMRobot-R2-v0]}
  # the same at a sixth of the learning rate (R1 seed 1: 65, 65, 90, 80, 85 % of the
  # evaluation env's tasks at 50-250k steps, against 65, 75, 65, 65, 10 % at 3e-4)
  - {name: ppo-bc-dynamic-lr, trainer: ppo_bc, warmstart_std: 0.1, bc: {expert: dynamic, demos: 200, dagger: 0},
     hyperparams: {target_kl: 0.02, learning_rate: 5.0e-5}, train: {keep_best: true},
     timesteps: 300000, seeds: [0, 1, 2],
     envs: [LMRobot-R1-v0, LMRobot-R2-v0]}
  # SB3 off-policy in mode control (agents/hyperparams/sac.yml, td3.yml)
  - {name: sac, trainer: sac, controls: [mode], seeds: [0, 1, 2],
     timesteps: {LMRobot-R1-v0: 150000, LMRobot-R2-v0: 150000, LMRobot-R3-v0: 300000}}
  - {name: td3, trainer: td3, controls: [mode], seeds: [0, 1, 2],
     timesteps: {LMRobot-R1-v0: 200000, LMRobot-R2-v0: 200000, LMRobot-R3-v0: 300000}}
  # the same with hindsight relabelling on the goal format (the goal/<id> entries of sac.yml, td3.yml)
  - {name: sac_her, trainer: sac, controls: [mode], obs_formats: [goal], timesteps: 300000, seeds: [0, 1, 2]}
  - {name: td3_her, trainer: td3, controls: [mode], obs_formats: [goal], timesteps: 300000, seeds: [0, 1, 2]}
  # offline RL with d3rlpy on the teachers' datasets (build them first: lm-envs collect --all);
  # each acts in its dataset's control: feedback (mode), dynamic (torque)
  - {name: bc-feedback-expert, trainer: offline, offline: {algo: bc, dataset: feedback-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: bc-feedback-medium, trainer: offline, offline: {algo: bc, dataset: feedback-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: iql-feedback-expert, trainer: offline, offline: {algo: iql, dataset: feedback-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: iql-feedback-medium, trainer: offline, offline: {algo: iql, dataset: feedback-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: td3bc-feedback-expert, trainer: offline, offline: {algo: td3_bc, dataset: feedback-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: cql-feedback-expert, trainer: offline, offline: {algo: cql, dataset: feedback-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: bc-dynamic-expert, trainer: offline, offline: {algo: bc, dataset: dynamic-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: iql-dynamic-expert, trainer: offline, offline: {algo: iql, dataset: dynamic-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: td3bc-feedback-medium, trainer: offline, offline: {algo: td3_bc, dataset: feedback-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: cql-feedback-medium, trainer: offline, offline: {algo: cql, dataset: feedback-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: td3bc-dynamic-expert, trainer: offline, offline: {algo: td3_bc, dataset: dynamic-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: cql-dynamic-expert, trainer: offline, offline: {algo: cql, dataset: dynamic-expert, steps: 5000}, seeds: [0, 1, 2]}
  - {name: bc-dynamic-medium, trainer: offline, offline: {algo: bc, dataset: dynamic-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: iql-dynamic-medium, trainer: offline, offline: {algo: iql, dataset: dynamic-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: td3bc-dynamic-medium, trainer: offline, offline: {algo: td3_bc, dataset: dynamic-medium, steps: 5000}, seeds: [0, 1, 2]}
  - {name: cql-dynamic-medium, trainer: offline, offline: {algo: cql, dataset: dynamic-medium, steps: 5000}, seeds: [0, 1, 2]}
  # the same BC and IQL agents with their normalised observations clipped at 10 (OfflineConfig.obs_clip)
  - {name: bc-dynamic-expert-clip, trainer: offline, offline: {algo: bc, dataset: dynamic-expert, steps: 5000, obs_clip: 10}, seeds: [0, 1, 2]}
  - {name: iql-dynamic-expert-clip, trainer: offline, offline: {algo: iql, dataset: dynamic-expert, steps: 5000, obs_clip: 10}, seeds: [0, 1, 2]}
seeds: [0, 1, 2, 3, 4]
train: {eval_freq: 50000, eval_episodes: 20, checkpoint_freq: 100000}
evaluation: {oracles: [stroke, feedback, dynamic], random: true, tasks: 100, sampled: true}
