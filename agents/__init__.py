"""RL agents for lm_envs (PPO, behaviour cloning): not implemented yet (issue 4)."""
