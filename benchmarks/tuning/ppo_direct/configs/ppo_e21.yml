brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.5)"
  env_kwargs:
    lock_min_speed: 1.5
