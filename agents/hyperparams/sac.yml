# SAC hyperparameters per env id, in rl-baselines3-zoo format:
#   python -m rl_zoo3.train --algo sac --gym-packages lm_envs --env LMRobot-R1-v0 \
#       --conf-file agents/hyperparams/sac.yml --env-kwargs max_episode_steps:400
# and `lm-envs train --algo sac` read the same file. The agent interface and the goal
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
  # 8 envs: one gradient step per 4 transitions (rl-zoo's SAC defaults for MuJoCo use 1 per 1;
  # 1 per 2 cost twice the time and did not learn more at 0.995)
  train_freq: 1
  gradient_steps: 2
  # 0.98 as in td3.yml: at PPO's 0.995 SAC too fell back after reaching the 2 m goals
  gamma: 0.98
  tau: 0.005
  # the entropy weight starts at 0.01 and adapts; SB3's 'auto' starts at 1, which outweighs
  # the normalised reward for tens of thousands of steps (R1: 0 % of 20 evaluation tasks
  # at 50k steps; from 0.01 at gamma 0.98: 100 % at 40k, 60k and 80k)
  ent_coef: 'auto_0.01'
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
