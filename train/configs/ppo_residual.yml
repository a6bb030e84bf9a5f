# PPO adding a residual to the reference PID's current on AircraftBrake-v1 (RL Zoo format).
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper: baselines.wrappers.ResidualPIDWrapper
  n_steps: 128
  batch_size: 512
  gamma: 0.99
