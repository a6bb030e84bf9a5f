# Trial e14: e13 (ppo_direct.yml) on brakes of every age, as ppo_direct_aged trains (a brake at
# life fraction ~U[0, 0.9] every 5 landings). A 2M-step training flies about 2,000 landings over
# 64 envs, about 31 per brake: without this wrapper every brake stays under about 10 % wear, while
# the validation, the edge set and the test fly 0, 0.5 and 0.9. Judged on fresh seeds 5-9 with the
# corner study's judge sets (e14_study.txt).
brake_env/AircraftBrake-v1:
  n_envs: 64
  n_timesteps: !!float 2e6
  policy: MlpPolicy
  normalize: true
  env_wrapper:
    - brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}
  n_steps: 64
  batch_size: 1024
  gamma: 0.995
  learning_rate: lin_1e-4
  policy_kwargs: "dict(log_std_init=-1.5)"
