"""``brake-train``: train a Stable-Baselines3 agent as the anti-skid controller, then benchmark it.

The agent trains on landings drawn from the 32-scenario pool (persistent
wear: each sub-env flies its brake landing after landing), in one of the
action modes ``direct`` (servo current; trained on the compiled batched
adapter :class:`brake_env.sb3_vec.BrakeSB3VecEnv`), ``slip`` (the agent sets the PID's
slip reference) or ``residual`` (the agent corrects the PID). At the end the
model is saved (``model.zip`` + ``model.json``) and evaluated with
``brake-eval``'s procedure against the reference PID on every scenario; the
comparison is written as JSON and printed as a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .common import ACTION_MODES, make_env, markdown_table
from .evaluate import evaluate


def _progress_callback(total: int):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class TqdmCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(total=total, unit="step", desc="brake-train", file=sys.stderr)

        def _on_step(self) -> bool:
            self.bar.n = self.num_timesteps
            self.bar.refresh() if self.num_timesteps % 2048 < self.training_env.num_envs else None
            return True

        def _on_training_end(self) -> None:
            self.bar.n = self.num_timesteps
            self.bar.close()

    return TqdmCallback()


def train(
    algo: str,
    timesteps: int,
    n_envs: int,
    seed: int,
    out: Path,
    action_mode: str,
    wear_weight: float | None,
    progress: bool = True,
    torch_threads: int = 1,
    vec: str = "auto",
    gamma: float = 0.99,
    normalize: bool = False,
) -> dict:
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(torch_threads)
    algo = algo.upper()
    if algo not in ("PPO", "SAC", "TD3", "A2C", "DDPG"):
        raise ValueError(f"unsupported algorithm {algo!r}")
    env_kwargs = {} if wear_weight is None else {"wear_weight": wear_weight}
    if vec == "auto":
        vec = "batched" if action_mode == "direct" else "dummy"
    if vec == "batched":
        if action_mode != "direct":
            raise ValueError("the batched adapter steps the raw env: use --vec dummy for the slip/residual modes")
        from stable_baselines3.common.vec_env import VecMonitor

        from brake_env.sb3_vec import BrakeSB3VecEnv

        venv = VecMonitor(BrakeSB3VecEnv(n_envs, seed=seed, **env_kwargs))
    elif vec == "dummy":
        venv = make_vec_env(lambda: make_env(action_mode, **env_kwargs), n_envs=n_envs, seed=seed)  # Monitor-wrapped
    else:
        raise ValueError(f"unknown --vec {vec!r}; expected auto, batched or dummy")
    if normalize:
        from stable_baselines3.common.vec_env import VecNormalize

        venv = VecNormalize(venv, gamma=gamma)
    kw = {}
    if algo == "PPO":
        n_steps = max(64, 2048 // n_envs)
        kw = {"n_steps": n_steps, "batch_size": max(64, n_steps * n_envs // 4)}
    model = getattr(sb3, algo)("MlpPolicy", venv, seed=seed, verbose=0, device="cpu", gamma=gamma, **kw)
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=_progress_callback(timesteps) if progress else None)
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    if normalize:
        venv.save(str(out / "vecnormalize.pkl"))  # observation statistics, applied by brake-eval
    meta = {
        "algo": algo,
        "timesteps": timesteps,
        "n_envs": n_envs,
        "seed": seed,
        "action_mode": action_mode,
        "wear_weight": wear_weight,
        "vec_env": vec,
        "gamma": gamma,
        "normalize": normalize,
        "train_seconds": wall,
        "steps_per_second": timesteps / wall,
    }
    (out / "model.json").write_text(json.dumps(meta, indent=2) + "\n")
    return meta


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="brake-train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--algo", default="PPO", help="PPO (default), SAC, TD3, A2C, DDPG")
    ap.add_argument("--timesteps", type=int, default=1_000_000)
    ap.add_argument("--n-envs", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--action-mode", choices=ACTION_MODES, default="direct")
    ap.add_argument("--wear-weight", type=float, default=None, help="reward weight of the wear cost (env default 0.1)")
    ap.add_argument("--out", type=Path, default=Path("results/agent"))
    ap.add_argument("--scenarios", default="all", help="evaluation scenarios")
    ap.add_argument(
        "--vec",
        default="auto",
        choices=["auto", "batched", "dummy"],
        help="batched: the compiled SB3 adapter (direct mode only, the default there); dummy: DummyVecEnv",
    )
    ap.add_argument("--gamma", type=float, default=0.99, help="discount factor")
    ap.add_argument("--normalize", action="store_true", help="VecNormalize observations and rewards")
    ap.add_argument("--torch-threads", type=int, default=1, help="torch CPU threads (1 is fastest for small MLPs)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    try:
        meta = train(
            args.algo,
            args.timesteps,
            args.n_envs,
            args.seed,
            args.out,
            args.action_mode,
            args.wear_weight,
            progress=not args.no_progress,
            torch_threads=args.torch_threads,
            vec=args.vec,
            gamma=args.gamma,
            normalize=args.normalize,
        )
    except ValueError as exc:
        ap.error(str(exc))
    agent, agent_sum = evaluate(str(args.out / "model.zip"), args.scenarios, args.seed, meta["algo"], args.action_mode)
    pid, pid_sum = evaluate("pid", args.scenarios, args.seed)
    rows = []
    for name, s in (("PID (reference)", pid_sum), (f"{meta['algo']} ({args.action_mode})", agent_sum)):
        rows.append({"policy": name, **s})
    cols = [
        ("policy", "policy", ""),
        ("n_stopped", "stopped", "d"),
        ("n_locked", "locked", "d"),
        ("mean_stopping_distance_m", "mean distance [m]", ".1f"),
        ("mean_stopping_time_s", "mean time [s]", ".2f"),
        ("mean_slip_rmse", "slip RMSE", ".4f"),
        ("mean_life_used_pct", "life used/landing [%]", ".3f"),
        ("mean_return", "mean return", ".3f"),
    ]
    print(markdown_table(rows, cols))
    (args.out / "evaluation.json").write_text(
        json.dumps(
            {
                "meta": meta,
                "agent": {"records": agent, "summary": agent_sum},
                "pid": {"records": pid, "summary": pid_sum},
            },
            indent=2,
        )
        + "\n"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
