# The reference benchmark: every robot in mode and torque control, PPO from scratch and
# from a BC clone of the feedback oracle, 5 seeds, evaluated on the 100 default tasks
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
algorithms:
  # PPO from scratch in the agent interface of ppo.yml (the README's rows)
  - {name: ppo, trainer: ppo, controls: [mode],
     timesteps: {LMRobot-R1-v0: 400000, LMRobot-R2-v0: 400000, LMRobot-R3-v0: 1500000}}
  # PPO in raw torque control (ppo.yml's torque/<id> entries)
  - {name: ppo, trainer: ppo, controls: [torque], timesteps: 1000000}
  # PPO from a DAgger clone of the feedback oracle
  - {name: ppo_bc, trainer: ppo_bc, warmstart_std: 0.3, bc: {demos: 200, dagger: 4, dagger_episodes: 50},
     timesteps: {LMRobot-R1-v0: 200000, LMRobot-R2-v0: 200000, LMRobot-R3-v0: 300000}}
  # the R3 recipe on ten training seeds never used before (the README's R3 row)
  - {name: ppo_unseen, trainer: ppo, controls: [mode], envs: [LMRobot-R3-v0], timesteps: 2000000,
     seeds: [100, 101, 102, 103, 104, 105, 106, 107, 108, 109]}
seeds: [0, 1, 2, 3, 4]
train: {eval_freq: 50000, eval_episodes: 20, checkpoint_freq: 100000}
evaluation: {oracles: [stroke, feedback, dynamic], random: true, tasks: 100, sampled: true}
