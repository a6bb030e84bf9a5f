# Health-aware PPO setting the reference PID's slip reference on AircraftBrake-v1 (RL Zoo format):
# ppo_slip_aged with the HUMS monitor's [RUL, mu_b estimate] of the last landing appended to the
# observation. Same brakes, steps and hyperparameters as its control arm ppo_slip_aged.
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
    - baselines.wrappers.SlipReferenceWrapper
    - monitor.wrappers.HUMSWrapper: {health_obs: true}
  n_steps: 128
  batch_size: 512
  gamma: 0.99
