# SBX's SAC (sbx-rl: SB3's SAC in JAX; pip install 'aircraft-brake-gym[sbx]') commanding the servo
# current directly on AircraftBrake-v1 (RL Zoo format): the kit's off-policy direct-current recipe.
# Chosen on validation landings only, in one trial (o1: benchmarks/tuning/sbx_sac_direct/o1_study.txt;
# docs/benchmark.md "Off-policy direct agents"): the PPO recipe's lessons carried over, gamma 0.995
# (sac_direct.yml's 0.99 released the brake on ice and snow: 54 % of the test landings stopped)
# and a smaller exploration noise (target entropy -2 instead of SAC's -1 per action dimension);
# 64 envs on the batched adapter with one gradient step per 64 transitions, which SBX runs at
# about 1,600-2,700 steps/s on 2 cores shared by two trainings. Its validation passes swing (o1:
# usable at 1.4M, 1.6M and 1.8M-2.0M steps of 2M), so the benchmark judges the validation-selected best/.
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 1
  tau: 0.005
  gamma: 0.995
  target_entropy: -2.0
