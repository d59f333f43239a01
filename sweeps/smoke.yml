# A few minutes on 2 cores: 2 robots x 2 seeds x a few thousand PPO steps, then the
# evaluation next to the stroke oracle and the report (python scripts/sweep.py sweeps/smoke.yml).
name: smoke
envs:
  - {id: LMRobot-R1-v0}
  - {id: LMRobot-R2-v0}
algorithms:
  - {name: ppo, trainer: ppo, timesteps: 4096, hyperparams: {n_epochs: 2}}
seeds: [0, 1]
train: {n_envs: 4, eval_freq: 2048, eval_episodes: 2, checkpoint_freq: 2048, max_episode_steps: 100}
evaluation: {oracles: [stroke], random: true, tasks: 5}
