# PPO hyperparameters per env id, in rl-baselines3-zoo format:
#   python -m rl_zoo3.train --algo ppo --gym-packages lm_envs --env LMRobot-R1-v0 \
#       --conf-file agents/hyperparams/ppo.yml
#       --env-kwargs max_episode_steps:400
# and scripts/train_ppo.py read the same file.
# The registered max_episode_steps fit the slow bracket oracle (150-400 s); for RL
# episodes are cut to a few times the stroke oracle's time-to-goal (R1/R2 400 steps,
# R3 800: agents.config.RL_EPISODE_STEPS). Pass it to gym.make (env_kwargs), not as a
# TimeLimit env_wrapper: make_vec_env puts Monitor inside env_wrapper, so Monitor
# would never see those episodes end (and EvalCallback would wait for them forever).
LMRobot-R1-v0: &defaults
  # the agent's action/observation parametrisation (agents/wrappers.py; evaluate.py
  # re-applies it from each run's agent.json); the env itself is unchanged.
  # MirrorSymmetry shows every task as the same travel direction (x -> -x is an exact
  # symmetry of the robots); without it scratch PPO learned one direction only
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation
  # training goals widen from 0.5 m to the default 2.0 m as the agent succeeds
  callback:
    - agents.callbacks.GoalCurriculum: {start: 0.5, step: 0.25, final: 2.0, threshold: 0.7}
  n_envs: 8
  n_timesteps: !!float 2e6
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

LMRobot-R2-v0:
  <<: *defaults

LMRobot-R3-v0: &r3
  <<: *defaults
  # R3's expert decides at 1-2 cm of error (stop, switch LOCOMOTION <-> MANIPULATION);
  # the fine error channel tanh(error / 5 cm) resolves that scale, and the stroke-room
  # channels tanh(room / 10 cm) of the leaf travel left to the fold and edge guards
  # tell a stroke's end apart (agents/wrappers.py): without them the mean action of
  # 3 of 10 unseen seeds stopped at a stroke's end (78-88 %); with them 91-100 %
  # (docs/decisions/018, docs/experiments.md)
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation: {fine_scale: 0.05, stroke_room: 0.1}
  # an entropy bonus keeps the first stage's exploration alive: without it about one
  # seed in three found no success on the 0.5 m goals for ~1M steps (its action std
  # shrinking meanwhile) and ended at 33-38 % (docs/experiments.md)
  ent_coef: 0.01

# Obstacle tasks (obstacles="random": 1-3 circles per reset, lm_envs.obstacles). The
# same agent interface: the obstacle slots (x relative to the shoulder, y, r, flag)
# pass through RelativeObservation, and MirrorSymmetry mirrors their x.
LMRobot-R1-Obstacles-v0:
  <<: *defaults

LMRobot-R2-Obstacles-v0:
  <<: *defaults

LMRobot-R3-Obstacles-v0:
  <<: *r3
  # the recipe of the README's obstacle rows (no entropy bonus, no stroke room)
  env_wrapper:
    - agents.wrappers.ContactCommand: {contact_speed: 0.5, hysteresis: 0.5}
    - agents.wrappers.MirrorSymmetry
    - agents.wrappers.RelativeObservation: {fine_scale: 0.05}
  ent_coef: 0.0

# Torque control (env kwarg control="torque": the raw, non-decoupled problem; key
# "<control>/<env id>", read by agents.config.load_hyperparams(env_id, control=...),
# not by rl_zoo3, which keys by env id only). No agent interface: the action is the
# joint torques (R3: and the two brake scores); the same PPO and goal curriculum.
torque/LMRobot-R1-v0: &torque
  <<: *defaults
  env_wrapper: []

torque/LMRobot-R2-v0:
  <<: *torque

torque/LMRobot-R3-v0:
  <<: *torque
