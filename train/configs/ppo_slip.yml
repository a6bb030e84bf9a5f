# PPO setting the reference PID's slip reference on AircraftBrake-v1 (RL Zoo format).
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper: baselines.wrappers.SlipReferenceWrapper
  n_steps: 128
  batch_size: 512
  gamma: 0.99
