# PPO commanding the servo current directly on AircraftBrake-v1 (RL Zoo format).
# brake-train --config train/configs/ppo_direct.yml, brake-benchmark --agent ppo_direct and
# python -m rl_zoo3.train --algo ppo --env brake_env/AircraftBrake-v1 --gym-packages brake_env \
#   --conf-file train/configs/ppo_direct.yml all read it. These are brake-train's v1 defaults
# (docs/results.md: 3 seeds, 1 of 3 with every landing stopped and no lock).
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 6e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.99
