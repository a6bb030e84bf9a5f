# ppo_direct_aged with the brake wear priced by the remaining life (env_kwargs wear_pricing:
# remaining, docs/environment.md): the control arm of ppo_direct_health_remaining. The fixed
# price of ppo_direct_aged gives a health-aware agent no reason to brake differently on a worn
# brake; this pricing does, so that the pair asks the health-aware question. Same brakes, steps
# and hyperparameters as ppo_direct_aged (trial e7's recipe); not tuned itself.
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  env_kwargs:
    wear_pricing: remaining
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.0)"
