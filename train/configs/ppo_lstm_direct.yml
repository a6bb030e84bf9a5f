# RecurrentPPO (sb3-contrib) commanding the servo current directly on AircraftBrake-v1 (RL Zoo
# format: RL Zoo calls it ppo_lstm). The LSTM replaces the frame stack: one BCU sample per step.
# A 64-unit LSTM and 500k steps: what fits the benchmark's budget on 2 CPU cores.
brake_env/AircraftBrake-v1:
  n_envs: 32
  n_timesteps: !!float 5e5
  policy: 'MlpLstmPolicy'
  normalize: true
  env_kwargs:
    history: 1
  n_steps: 128
  batch_size: 1024
  n_epochs: 5
  gamma: 0.99
  policy_kwargs: "dict(lstm_hidden_size=64, net_arch=[64, 64])"
