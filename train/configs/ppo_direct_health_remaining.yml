# Health-aware PPO direct current with the brake wear priced by the remaining life: ppo_direct_health
# (the HUMS's [RUL, mu_b estimate] of the last landing in the observation) trained on the
# remaining-life reward of ppo_direct_aged_remaining, its control arm. Same brakes, steps and
# hyperparameters; not tuned itself.
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  env_kwargs:
    wear_pricing: remaining
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
    - monitor.wrappers.HUMSWrapper: {health_obs: true}
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.0)"
