# PPO direct current on AircraftBrake-v1, trained on brakes of every age (RL Zoo format): a brake
# at life fraction ~U[0, 0.9] is installed every 5 landings. The control arm of ppo_direct_health.
# 1M steps per seed (the 6M of ppo_direct did not fit the reference run's budget with the HUMS in
# the loop): compare it with ppo_direct_health, trained identically, not with ppo_direct.
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
