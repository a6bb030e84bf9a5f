# PPO setting the reference PID's slip reference on AircraftBrake-v1, trained on brakes of every
# age (RL Zoo format): a brake at life fraction ~U[0, 0.9] installed every 5 landings. The control
# arm of ppo_slip_health: ppo_slip's steps and hyperparameters, on the batched adapter.
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
    - baselines.wrappers.SlipReferenceWrapper
  n_steps: 128
  batch_size: 512
  gamma: 0.99
