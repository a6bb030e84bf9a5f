# Health-aware PPO direct current on AircraftBrake-v1 (RL Zoo format): ppo_direct_aged with the
# HUMS monitor's [RUL, mu_b estimate] of the last landing appended to the observation (the paper's
# future work: the monitor feeding the anti-skid). Same brakes, steps and hyperparameters: the
# direct-current recipe of trial e7 (ppo_direct.yml with log_std_init -1.0, before e13's -1.5),
# on the batched adapter with the HUMS in the loop.
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
    - monitor.wrappers.HUMSWrapper: {health_obs: true}
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.0)"
