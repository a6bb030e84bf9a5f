# SBX's CrossQ (sbx-rl, JAX; pip install 'aircraft-brake-gym[sbx]') commanding the servo current
# directly on AircraftBrake-v1 (RL Zoo format). sac_direct.yml's envs, steps, buffer and replay
# ratio with CrossQ's own defaults (learning rate 1e-3, policy delay 3, batch renormalization and
# no target network, hence no tau), not tuned for the kit yet.
brake_env/AircraftBrake-v1:
  n_envs: 16
  n_timesteps: !!float 4e5
  policy: 'MlpPolicy'
  normalize: true
  buffer_size: 400000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 4
  gamma: 0.99
