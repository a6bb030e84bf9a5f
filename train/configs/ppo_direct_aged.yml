# PPO direct current on AircraftBrake-v1, trained on brakes of every age (RL Zoo format): a brake
# at life fraction ~U[0, 0.9] is installed every 5 landings. The control arm of ppo_direct_health:
# the direct-current recipe of the study's trial e7 (benchmarks/tuning/ppo_direct: ppo_direct.yml's
# steps and hyperparameters but log_std_init -1.0, where e13 took ppo_direct.yml to -1.5), on
# brakes of every age; the committed runs of the pair were trained with it, before the edge set.
# Compare it with ppo_direct_health, trained identically. (e13 on every age: trial e14.)
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.0)"
