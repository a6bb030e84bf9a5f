# SBX's SAC (sbx-rl: SB3's SAC in JAX; pip install 'aircraft-brake-gym[sbx]') commanding the servo
# current directly on AircraftBrake-v1 (RL Zoo format). sac_direct.yml's settings, not tuned for
# SBX yet: 16 envs, 4 gradient steps per 16 transitions (replay ratio 1/4).
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 400000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 4
  tau: 0.005
  gamma: 0.99
