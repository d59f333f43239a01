# The reference benchmark: every robot, mode and torque control, PPO from scratch and
# from a BC clone of the feedback oracle, 5 seeds, evaluated on the 100 default tasks
# next to the stroke and feedback oracles. Cost on a 2-core machine: see the README.
# Parts of it: copy the file and keep the entries you want (the folder layout and the
# report are the same).
name: benchmark
envs:
  - {id: LMRobot-R1-v0}
  - {id: LMRobot-R2-v0}
  - {id: LMRobot-R3-v0}
  - {id: LMRobot-R1-v0, kwargs: {control: torque}}
  - {id: LMRobot-R2-v0, kwargs: {control: torque}}
  - {id: LMRobot-R3-v0, kwargs: {control: torque}}
algorithms:
  - {name: ppo, trainer: ppo, timesteps: 2000000}
  - {name: ppo_bc, trainer: ppo_bc, timesteps: 1000000, warmstart_std: 0.3,
     bc: {demos: 200, dagger: 4, dagger_episodes: 50}}
seeds: [0, 1, 2, 3, 4]
train: {eval_freq: 50000, eval_episodes: 20, checkpoint_freq: 100000}
evaluation: {oracles: [stroke, feedback], random: true, tasks: 100, sampled: true}
