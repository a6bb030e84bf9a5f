"""Train RLlib's PPO (new API stack) on AircraftBrake-v1 for a few iterations.

    python examples/rllib_ppo.py --iterations 2                 # a local Ray instance
    python examples/rllib_ppo.py --iterations 50 --address auto # on a node of a Ray cluster

The env is registered with ``ray.tune.registry.register_env`` under the name
``AircraftBrake-v1``; its ``env_config`` dict is passed to ``gymnasium.make`` as keyword
arguments (e.g. ``{"split": "v1-unseen-runways"}``), so every RLlib env runner builds the same
env as ``gymnasium.make("brake_env/AircraftBrake-v1", **env_config)``. Needs the ``[ray]`` extra.
"""

from __future__ import annotations

import argparse
import json
import os


def env_creator(env_config: dict):
    import gymnasium as gym

    import brake_env  # noqa: F401  (registers the env ids)

    return gym.make("brake_env/AircraftBrake-v1", **dict(env_config))


def build(env_config: dict | None = None, num_env_runners: int = 0, batch: int = 1000, seed: int = 0):
    """The PPO algorithm (new API stack: RLModule, Learner, EnvRunner) on the registered env."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune.registry import register_env

    register_env("AircraftBrake-v1", env_creator)
    config = (
        PPOConfig()
        .environment("AircraftBrake-v1", env_config=env_config or {})
        .env_runners(num_env_runners=num_env_runners, rollout_fragment_length="auto")
        .training(train_batch_size_per_learner=batch, minibatch_size=min(250, batch), num_epochs=2, gamma=0.99)
        .debugging(seed=seed)
    )
    return config.build_algo()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=2, help="PPO training iterations")
    ap.add_argument("--batch", type=int, default=1000, help="env steps per iteration")
    ap.add_argument("--num-env-runners", type=int, default=0, help="remote env runners (0: sample in the driver)")
    ap.add_argument("--address", default=None, help="Ray cluster address (default: a local instance)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    from brake_env.cli import exit_unless_extra

    exit_unless_extra("ray", "examples/rllib_ppo.py")
    if args.iterations < 1 or args.batch < 1 or args.num_env_runners < 0:
        ap.error("--iterations and --batch must be >= 1, --num-env-runners >= 0")
    import ray

    started = not ray.is_initialized()  # (a caller's Ray, e.g. a test's, is used as it is)
    if started and args.address is None:
        os.environ.setdefault("RAY_worker_niceness", "0")  # Ray's default 15 starves on a busy machine
        ray.init(num_cpus=max(2, args.num_env_runners + 1), include_dashboard=False, log_to_driver=False)
    elif started:
        ray.init(address=args.address)
    algo = build(num_env_runners=args.num_env_runners, batch=args.batch, seed=args.seed)
    try:
        for i in range(args.iterations):
            r = algo.train()
            runners = r.get("env_runners", {})
            print(json.dumps({
                "iteration": i + 1,
                "env_steps": runners.get("num_env_steps_sampled_lifetime"),
                "episodes": runners.get("num_episodes_lifetime"),
                "episode_return_mean": runners.get("episode_return_mean"),
            }), flush=True)  # fmt: skip
    finally:
        algo.stop()
        if started:
            ray.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
