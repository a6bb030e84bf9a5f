# SBX's TQC (sbx-rl: sb3-contrib's TQC in JAX; pip install 'aircraft-brake-gym[sbx]') commanding the
# servo current directly on AircraftBrake-v1 (RL Zoo format). sac_direct.yml's settings and TQC's
# defaults (2 critics of 25 quantiles, the top 2 per critic dropped), not tuned for the kit yet.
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
