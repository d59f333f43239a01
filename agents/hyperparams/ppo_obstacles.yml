# PPO on the obstacle ids with the stroke-room channels (the sweep's ppo-room part:
# `conf_file: ppo_obstacles.yml`). ppo.yml's obstacle entries (the README's 200k-step
# PPO rows) keep the mode-control recipe of R1/R2; here RelativeObservation adds
# tanh(room / 10 cm) of the leaf travel left to the fold and edge guards, as R3's mode
# recipe does. R1-Obstacles' PPO failures end pushing at the side's edge guard (the
# fixed point the channel resolves on R3): one seed of 1.5M steps solved 77 % with it,
# 47 % without (docs/experiments.md, "Obstacles and the geometric oracle").
LMRobot-R1-Obstacles-v0: &room
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation: {stroke_room: 0.1}
  callback:
    - agents.callbacks.GoalCurriculum: {start: 0.5, step: 0.25, final: 2.0, threshold: 0.7}
  n_envs: 8
  n_timesteps: !!float 1.5e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[256, 256], vf=[256, 256]), log_std_init=-1.0)"

LMRobot-R2-Obstacles-v0:
  <<: *room
