# Health-aware PPO direct current on AircraftBrake-v1 (RL Zoo format): ppo_direct_aged with the
# HUMS monitor's [RUL, mu_b estimate] of the last landing appended to the observation (the paper's
# future work: the monitor feeding the anti-skid). Same brakes, steps and hyperparameters.
# 1M steps per seed, as its control arm ppo_direct_aged (DummyVecEnv: the HUMS runs after every
# landing of every sub-env).
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
    - monitor.wrappers.HUMSWrapper: {health_obs: true}
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
