# PPO commanding the servo current directly on AircraftBrake-v1 (RL Zoo format): the kit's tuned
# direct-current recipe, and what `brake train --action-mode direct` uses without --config.
# brake-train --config train/configs/ppo_direct.yml, brake-benchmark --agent ppo_direct and
# python -m rl_zoo3.train --algo ppo --env brake_env/AircraftBrake-v1 --gym-packages brake_env \
#   --conf-file train/configs/ppo_direct.yml all read it.
# Chosen on validation landings only: the study benchmarks/tuning/ppo_direct (trial e13, after
# e7; docs/benchmark.md "Direct-current recipe"). Against the v1 defaults (3e-4, gamma 0.99,
# log_std_init 0), which collapsed after 200k steps, a lower, decaying learning rate, a small
# initial policy std and gamma 0.995 made every seed usable on validation; an initial std of
# e^-1.5 (e7: e^-1) then took the locks on the ice set under validation-drawn aircraft (the
# study's ice check, never a test landing) from 25 of 480 landings to 4 over five seeds' best/.
# 2M steps: a policy can still drift between passes, and a longer run gives the validation
# (every 100k steps in the benchmark) more checkpoints to choose from; the benchmark judges best/.
# Trial e21 (benchmarks/tuning/ppo_direct/e21_study.txt) then gave the training envs a stricter
# lock criterion than the task's, a lock above 1.5 m/s instead of 3 (validation and test keep 3):
# on fresh seeds 5-9 and 864 judge landings each, none of them validation or test landings,
# 5 of 5 seeds clean against e13's 4 of 5 (the late locks of heavy aircraft at 3-4 m/s gone).
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.5)"
  env_kwargs:
    lock_min_speed: 1.5
