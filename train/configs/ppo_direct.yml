# PPO commanding the servo current directly on AircraftBrake-v1 (RL Zoo format): the kit's tuned
# direct-current recipe, and what `brake train --action-mode direct` uses without --config.
# brake-train --config train/configs/ppo_direct.yml, brake-benchmark --agent ppo_direct and
# python -m rl_zoo3.train --algo ppo --env brake_env/AircraftBrake-v1 --gym-packages brake_env \
#   --conf-file train/configs/ppo_direct.yml all read it.
# Chosen on the validation landings only (train.validation; docs/benchmark.md, "Direct-current
# recipe"): against the v1 defaults (3e-4, gamma 0.99, log_std_init 0), a lower, decaying learning
# rate, an initial policy std of e^-1 and gamma 0.995 made every one of 5 seeds usable on validation
# within 1M steps (400k-800k), where the defaults collapsed after 200k. The benchmark judges each
# seed's validation-selected checkpoint (best/).
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 1e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.0)"
