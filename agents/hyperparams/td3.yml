# TD3 hyperparameters per env id, in rl-baselines3-zoo format:
#   python -m rl_zoo3.train --algo td3 --gym-packages lm_envs --env LMRobot-R1-v0 \
#       --conf-file agents/hyperparams/td3.yml --env-kwargs max_episode_steps:400
# and `lm-envs train --algo td3` read the same file. The agent interface and the goal
# curriculum are PPO's (ppo.yml): the same action and observation for every family.
LMRobot-R1-v0: &defaults
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation
  callback:
    - agents.callbacks.GoalCurriculum: {start: 0.5, step: 0.25, final: 2.0, threshold: 0.7}
  n_envs: 8
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  # 8 envs: one gradient step per 4 transitions (R1, seed 0: 100 % of 20 evaluation
  # tasks at 75k steps, ~280 steps/s; one per 2 transitions: ~160 steps/s)
  train_freq: 1
  gradient_steps: 2
  # 0.98, not PPO's 0.995: at 0.995 a step's effect on Q was below the critic's error and
  # every R1 run fell back after reaching 100 % (seed 1: 85 % of 20 evaluation tasks at
  # 50k steps, 0 % at 100k); at 0.98, 100 % at every evaluation from 80k to 140k steps
  gamma: 0.98
  tau: 0.005
  # exploration: Gaussian action noise of std 0.1 (rl-zoo's keys)
  noise_type: 'normal'
  noise_std: 0.1
  policy_kwargs: "dict(net_arch=[256, 256])"

LMRobot-R2-v0:
  <<: *defaults

LMRobot-R3-v0:
  <<: *defaults
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation: {fine_scale: 0.05}
  n_timesteps: !!float 1e6

# The goal format with hindsight relabelling (env kwarg obs_format="goal"; key
# "goal/<env id>"): the observation is the Dict of observation, achieved_goal and
# desired_goal, HER relabels stored transitions with goals reached later in their
# episode and the env's compute_reward (-distance). ContactCommand only: mirroring
# and relative errors would change the goals HER relabels; no goal curriculum: HER's
# relabelled goals take its place. The saved agent reads the
# Dict flattened (agents.wrappers.FlattenGoal, appended by agents.train).
goal/LMRobot-R1-v0: &goal
  <<: *defaults
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
  callback: []
  policy: 'MultiInputPolicy'
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future}

goal/LMRobot-R2-v0:
  <<: *goal

goal/LMRobot-R3-v0:
  <<: *goal
  n_timesteps: !!float 1e6
