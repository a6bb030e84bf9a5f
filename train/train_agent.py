"""``brake-train``: train a Stable-Baselines3 agent as the anti-skid controller, then benchmark it.

The agent trains on ``AircraftBrake-v1`` by default (``--env v0`` for v0): landings drawn from
the training distribution of the split (``--split``, default ``v1``: randomized mass and
runway friction, the paper's 32 scenarios kept for the test), with persistent brake and tire
wear (each sub-env flies its brake landing after landing), in one of the
action modes ``direct`` (servo current; trained on the compiled batched
adapter :class:`train.sb3_vec.BrakeSB3VecEnv`), ``slip`` (the agent sets the PID's
slip reference) or ``residual`` (the agent corrects the PID). At the end the
model is saved (``model.zip`` + ``model.json``) and evaluated with
``brake-eval``'s procedure against the reference PID on every scenario; the
comparison is written as JSON and printed as a markdown table.
"""

from __future__ import annotations

import argparse
import inspect
import json
import shlex
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

from brake_env import cli
from brake_env.cli import Interrupted
from brake_env.files import atomic_open, check_lock_free, log_lock, write_json
from brake_env.splits import SPLITS

from .agent_config import MAX_N_ENVS
from .common import (
    ACTION_MODES,
    ENV_VERSIONS,
    OFF_POLICY_ALGOS,
    SB3_ALGOS,
    algo_class,
    check_env_version,
    make_env,
    markdown_table,
    policy_name,
    read_model_meta,
)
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


EVAL_SEED = 100_000
"""Evaluation seed of the periodic test-split evaluation (disjoint from training seeds)."""

CHECKPOINT_DIR = "checkpoint"
"""Sub-folder of ``--out`` holding the resumable state of an unfinished training."""


def _check_hyper(
    algo: str, timesteps: int, n_envs: int, gamma: float, torch_threads: int, vec: str, mode: str, wrapped: bool = False
):
    if algo.upper() not in SB3_ALGOS:
        raise ValueError(f"unsupported algorithm {algo!r}; expected one of {SB3_ALGOS}")
    for name, v in (("timesteps", timesteps), ("n_envs", n_envs), ("torch_threads", torch_threads)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    if n_envs > MAX_N_ENVS:
        raise ValueError(f"n_envs must be at most {MAX_N_ENVS} (each is a full env), got {n_envs}")
    if not (isinstance(gamma, (int, float)) and 0.0 < gamma <= 1.0):
        raise ValueError(f"gamma must be in (0, 1], got {gamma!r}")
    if mode not in ACTION_MODES:
        raise ValueError(f"unknown action mode {mode!r}; expected one of {ACTION_MODES}")
    if vec not in ("auto", "batched", "dummy"):
        raise ValueError(f"unknown --vec {vec!r}; expected auto, batched or dummy")
    if vec == "batched" and mode != "direct":
        raise ValueError("the batched adapter steps the raw env: use --vec dummy for the slip/residual modes")
    if vec == "batched" and wrapped:
        raise ValueError("the batched adapter steps the raw env: use --vec dummy with --health-obs / --brake-age")


def _make_venv(settings: dict):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    env_kwargs = {} if settings["wear_weight"] is None else {"wear_weight": settings["wear_weight"]}
    env = settings.get("env", "v0")  # checkpoints from before v1 trained v0
    for key in ("history", "split"):
        if settings.get(key) is not None:
            env_kwargs[key] = settings[key]
    n, seed, mode = settings["n_envs"], settings["seed"], settings["action_mode"]
    wrap = {"health_obs": bool(settings.get("health_obs")), "brake_age": settings.get("brake_age")}
    if settings["vec_env"] == "batched":
        from train.sb3_vec import BrakeSB3VecEnv

        venv = VecMonitor(BrakeSB3VecEnv(n, seed=seed, version=int(env[1:]), **env_kwargs))
    else:
        venv = make_vec_env(lambda: make_env(mode, env, **wrap, **env_kwargs), n_envs=n, seed=seed)  # Monitor-wrapped
    if settings["normalize"]:
        venv = VecNormalize(venv, gamma=settings["gamma"])
    return venv


def _save_model_files(folder: Path, model, venv, meta: dict, off_policy: bool, checkpoint: bool) -> None:
    """model.zip, model.json, vecnormalize.pkl (when normalized) and, for a checkpoint, the
    replay buffer and the training env's state; every file atomically."""
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    with atomic_open(folder / "model.zip", "wb") as f:
        model.save(f)
    stale = folder / "vecnormalize.pkl"
    if isinstance(venv, VecNormalize):
        with atomic_open(stale, "wb") as f:
            pickle.dump(venv, f)  # what VecNormalize.save writes (statistics, not the env)
    elif stale.exists():
        stale.unlink()  # from an earlier model in this folder: it does not belong to this one
    if checkpoint:
        if off_policy:
            with atomic_open(folder / "replay_buffer.pkl", "wb") as f:
                model.save_replay_buffer(f)
        with atomic_open(folder / "env.pkl", "wb") as f:
            pickle.dump(_env_snapshot(venv), f)  # the brakes' wear and every landing in flight
    write_json(folder / "model.json", meta)


def _env_snapshot(venv) -> dict:
    """The training env's state: the innermost VecEnv whole, each VecEnvWrapper's own attributes
    (SB3's wrappers keep unpicklable class attributes, rebuilt by :func:`_env_restore`)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    wrappers = []
    while isinstance(venv, VecEnvWrapper):
        wrappers.append({k: v for k, v in venv.__dict__.items() if k not in ("venv", "class_attributes")})
        venv = venv.venv
    return {"wrappers": wrappers, "base": venv}


def _env_restore(fresh, snap: dict):
    """Put a :func:`_env_snapshot` into a freshly built env of the same settings."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    v, last = fresh, None
    for d in snap["wrappers"]:
        if not isinstance(v, VecEnvWrapper):
            raise ValueError("the checkpoint's env does not match its settings")
        v.__dict__.update(d)
        last, v = v, v.venv
    if last is None:
        return snap["base"]
    last.venv = snap["base"]
    return fresh


def train(*args, **kwargs) -> dict:
    with log_lock(Path(inspect.signature(_train).bind(*args, **kwargs).arguments["out"]) / CHECKPOINT_DIR):
        return _train(*args, **kwargs)


def _train(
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
    checkpoint_every: int = 0,
    resume: bool = False,
    tensorboard: Path | None = None,
    env: str = "v1",
    history: int | None = None,
    split: str | None = None,
    hyperparams: dict | None = None,
    eval_every: int = 0,
    health_obs: bool = False,
    brake_age: dict | None = None,
) -> dict:
    """Train (or, with ``resume``, continue from ``out/checkpoint``) and save ``out/model.zip`` + ``model.json``.

    A checkpoint (model, normalization statistics, replay buffer of off-policy algorithms and the
    training env with its brakes) is written every ``checkpoint_every`` steps (0: never) and on
    Ctrl-C, which then raises :class:`brake_env.cli.Interrupted` (a second Ctrl-C, which does not
    wait for the checkpoint, too: it names the last checkpoint kept, if any). With ``resume`` the
    settings come from the checkpoint and training continues to its ``timesteps`` (``timesteps``
    may raise the target; :func:`main` refuses flags that contradict the checkpoint). One training
    at a time writes into ``out`` (:func:`brake_env.files.log_lock` of its checkpoint: another
    one raises ``ValueError``).
    """
    import pickle

    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    ck = out / CHECKPOINT_DIR
    if resume:
        meta_ck = read_model_meta(ck / "model.zip")
        if meta_ck is None or "settings" not in meta_ck:
            raise ValueError(f"no checkpoint to resume in {ck}")
        settings = dict(meta_ck["settings"])
        if timesteps is not None:
            settings["timesteps"] = max(int(timesteps), int(settings["timesteps"]))
    else:
        if vec == "auto":
            vec = "batched" if action_mode == "direct" and not (health_obs or brake_age) else "dummy"
        settings = {
            "algo": algo.upper(),
            "timesteps": timesteps,
            "n_envs": n_envs,
            "seed": seed,
            "action_mode": action_mode,
            "wear_weight": wear_weight,
            "vec_env": vec,
            "gamma": gamma,
            "normalize": normalize,
            "checkpoint_every": checkpoint_every,
            "tensorboard": None if tensorboard is None else str(tensorboard),
            "env": check_env_version(env),
            "history": history,
            "split": split,
            "hyperparams": dict(hyperparams or {}),
            "eval_every": eval_every,
            "health_obs": bool(health_obs),
            "brake_age": None if brake_age is None else dict(brake_age),
        }
    s = settings
    _check_hyper(
        s["algo"],
        s["timesteps"],
        s["n_envs"],
        s["gamma"],
        torch_threads,
        s["vec_env"],
        s["action_mode"],
        bool(s.get("health_obs") or s.get("brake_age")),
    )
    torch.set_num_threads(torch_threads)
    cls = algo_class(s["algo"])
    off_policy = s["algo"] in OFF_POLICY_ALGOS
    if resume:
        with (ck / "env.pkl").open("rb") as f:
            venv = _env_restore(_make_venv(s), pickle.load(f))
        model = cls.load(ck / "model.zip", env=venv, device="cpu")
        if off_policy:
            model.load_replay_buffer(ck / "replay_buffer.pkl")
    else:
        venv = _make_venv(s)
        kw = {}
        if s["algo"] in ("PPO", "RECURRENTPPO"):
            n_steps = max(64, 2048 // s["n_envs"])
            kw = {"n_steps": n_steps, "batch_size": max(64, n_steps * s["n_envs"] // 4)}
        from .agent_config import check_hyperparams, schedules

        kw.update({"gamma": s["gamma"], **schedules(check_hyperparams("", s.get("hyperparams", {})))})
        try:
            model = cls(
                policy_name(s["algo"]),
                venv,
                seed=s["seed"],
                verbose=0,
                device="cpu",
                tensorboard_log=s.get("tensorboard"),
                **kw,
            )
        except TypeError as exc:
            raise ValueError(f"{s['algo']} does not take these hyperparameters: {exc}") from None
    obs_history = int(venv.get_attr("history")[0])  # what the observation holds, recorded for evaluation
    done_before = int(model.num_timesteps)
    remaining = s["timesteps"] - done_before

    def meta(status: str, wall: float) -> dict:
        m = {
            **{k: s[k] for k in ("algo", "timesteps", "n_envs", "seed", "action_mode", "wear_weight", "gamma")},
            "env": s.get("env", "v0"),
            "history": obs_history,
            "split": s.get("split") or ("v1" if s.get("env") == "v1" else "paper32"),
            "vec_env": s["vec_env"],
            "normalize": s["normalize"],
            "health_obs": bool(s.get("health_obs")),
            "brake_age": s.get("brake_age"),
            "status": status,
            "num_timesteps": int(model.num_timesteps),
            "train_seconds": wall,
            "steps_per_second": (model.num_timesteps - done_before) / wall if wall > 0 else None,
            "settings": s,
        }
        return m

    t0 = time.perf_counter()

    def save_checkpoint() -> None:
        _save_model_files(ck, model, venv, meta("checkpoint", time.perf_counter() - t0), off_policy, True)

    stop = {"requested": False}

    class Checkpoints(BaseCallback):
        """Periodic checkpoints; ends training cleanly (between env steps) after Ctrl-C."""

        def __init__(self, every: int):
            super().__init__()
            self.every, self.next = every, (model.num_timesteps // every + 1) * every if every else None

        def _on_step(self) -> bool:
            if self.next is not None and self.num_timesteps >= self.next:
                save_checkpoint()
                self.next += self.every
            return not stop["requested"]

    def on_sigint(signum, frame):  # first Ctrl-C: stop at the next env step; a second one aborts
        stop["requested"] = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    from .callbacks import LandingMetricsCallback, TestSplitEvalCallback, test_split_eval_env

    callbacks = [Checkpoints(s["checkpoint_every"]), LandingMetricsCallback()]
    evaluator = None
    if s.get("eval_every"):

        def save_best() -> None:
            _save_model_files(out / "best", model, venv, meta("best", time.perf_counter() - t0), off_policy, False)

        evaluator = TestSplitEvalCallback(test_split_eval_env(s, EVAL_SEED), s["eval_every"], EVAL_SEED, save_best)
        callbacks.append(evaluator)
    if progress:
        callbacks.append(_progress_callback(s["timesteps"]))
    if remaining > 0:
        # Ctrl-C saves a checkpoint; only the main thread may handle signals (a Ray Tune trial
        # trains in a worker thread, where Tune itself handles the stop)
        main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
        again = f"brake-train --resume --out {shlex.quote(str(out))}"
        try:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                reset_num_timesteps=False,
                tb_log_name=f"{s['algo']}_{s['action_mode']}_seed{s['seed']}",
            )
        except KeyboardInterrupt:  # a second Ctrl-C: no checkpoint now; the last one (if any) is kept
            last = read_model_meta(ck / "model.zip") if (ck / "model.zip").exists() else None
            if last is None:
                raise Interrupted(
                    f"aborted at {model.num_timesteps}/{s['timesteps']} steps; no checkpoint was saved"
                ) from None
            raise Interrupted(
                f"aborted at {model.num_timesteps}/{s['timesteps']} steps; the last checkpoint "
                f"({last.get('num_timesteps')} steps) is kept in {ck}; continue with: {again}"
            ) from None
        finally:
            if main_thread:
                signal.signal(signal.SIGINT, previous)
        if stop["requested"]:
            save_checkpoint()
            raise Interrupted(
                f"{model.num_timesteps}/{s['timesteps']} steps done; checkpoint saved in {ck}; continue with: {again}"
            )
    wall = time.perf_counter() - t0
    final = meta("complete", wall)
    if evaluator is not None:
        final["eval_history"] = evaluator.history  # the periodic test-split evaluations
    _save_model_files(out, model, venv, final, off_policy, False)
    if ck.exists():
        shutil.rmtree(ck)
    return final


train.__doc__ = _train.__doc__
train.__signature__ = inspect.signature(_train)  # type: ignore[attr-defined]


def default_timesteps(args) -> int:
    """6M env steps for the direct mode on v1 (about 4.5 min on the batched adapter, 2 cores:
    PPO stopped 30/32 landings with 2 locks at 3M steps and 32/32 with none at 6M, seed 0),
    1M otherwise (the PID modes run the Python wrappers, ~10x slower per step)."""
    return 6_000_000 if args.action_mode == "direct" and args.env == "v1" else 1_000_000


def train_config(cfg_path: str, seed: int, out: str, timesteps: int | None, overrides: dict | None = None) -> str:
    """Train seed ``seed`` of an agent configuration (:func:`train.agent_config.load_config`) into
    ``out`` without a progress bar (a benchmark worker, a Tune trial); returns the model path.
    ``overrides``: hyperparameters (and ``n_envs``) replacing the configuration's (a sweep's trial)."""
    from .agent_config import check_count, load_config

    cfg = load_config(cfg_path)
    hp = {**cfg.hyperparams, **{k: v for k, v in (overrides or {}).items() if k != "n_envs"}}
    train(
        cfg.algo,
        timesteps or cfg.timesteps,
        check_count("n_envs", (overrides or {}).get("n_envs", cfg.n_envs)),
        seed,
        Path(out),
        cfg.action_mode,
        None,
        progress=False,
        gamma=float(hp.get("gamma", 0.99)),
        normalize=cfg.normalize,
        checkpoint_every=0,
        env=cfg.env,
        history=cfg.history,
        hyperparams={k: v for k, v in hp.items() if k != "gamma"},
        health_obs=cfg.health_obs,
        brake_age=cfg.brake_age,
    )
    return str(Path(out) / "model.zip")


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake-train", __doc__)
    ap.add_argument("--algo", default=None, type=str.upper, choices=SB3_ALGOS, help="SB3 algorithm (default PPO)")
    ap.add_argument(
        "--config",
        default=None,
        help="an agent configuration: a shipped name (ppo_direct, ppo_slip, ppo_residual) or an RL Zoo-format "
        "YAML file; it sets the algorithm, env, action mode, envs, steps, normalization and hyperparameters",
    )
    ap.add_argument(
        "--timesteps",
        type=cli.positive_int,
        default=None,
        help="env steps to train (none given: 6000000 for the direct mode on v1, 1000000 otherwise; "
        "with --resume the checkpoint's target)",
    )
    ap.add_argument("--n-envs", type=cli.positive_int, default=None, help="parallel training envs (default 64)")
    cli.add_seed(ap, help="training seed (an integer >= 0)")
    ap.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default=None,
        help="(default slip) what the agent's action sets: the PID's slip reference (slip, the best out of the box: "
        "see the README's results table), a residual on the PID's current, or the current itself (direct)",
    )
    ap.add_argument("--wear-weight", type=float, default=None, help="reward weight of the wear cost (env default 0.1)")
    ap.add_argument("--out", type=cli.output_dir, default=Path("results/agent"), help="output folder")
    ap.add_argument("--scenarios", type=cli.scenario_list, default="all", help="evaluation scenarios after training")
    ap.add_argument(
        "--vec",
        default="auto",
        choices=["auto", "batched", "dummy"],
        help="batched: the compiled SB3 adapter (direct mode only, the default there); dummy: DummyVecEnv",
    )
    ap.add_argument("--gamma", type=float, default=None, help="discount factor, in (0, 1] (default 0.99)")
    ap.add_argument(
        "--normalize",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="VecNormalize observations and rewards (default: on for v1, off for v0)",
    )
    ap.add_argument("--env", choices=ENV_VERSIONS, default=None, help="env version to train on (default v1)")
    ap.add_argument(
        "--history", type=cli.positive_int, default=None, help="BCU samples per observation (default: the env's; v1 4)"
    )
    ap.add_argument(
        "--split",
        choices=sorted(SPLITS),
        default=None,
        help="training scenarios: a named split (default: v1's randomized distribution; v0: the 32-scenario pool)",
    )
    ap.add_argument(
        "--checkpoint-every", type=int, default=100_000, help="save a resumable checkpoint every N steps (0: never)"
    )
    ap.add_argument(
        "--eval-every",
        type=int,
        default=500_000,
        help="evaluate on the 32 test scenarios every N steps (logged under eval/, the best model saved to "
        "OUT/best/; 0: never)",
    )
    ap.add_argument(
        "--health-obs",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="health-aware agent: append the HUMS monitor's [RUL, mu_b estimate] of the last landing to the "
        "observation (monitor.HUMSWrapper(health_obs=True); DummyVecEnv)",
    )
    ap.add_argument(
        "--brake-age",
        type=_brake_age,
        default=None,
        help="LOW,HIGH,EVERY: train on brakes of random age, a brake at life fraction ~U[LOW, HIGH] installed "
        "every EVERY landings (brake_env.wrappers.RandomBrakeAge; DummyVecEnv), e.g. 0,0.9,5",
    )
    ap.add_argument("--resume", action="store_true", help="continue the unfinished training in --out")
    ap.add_argument("--overwrite", action="store_true", help="replace a model already in --out")
    ap.add_argument("--torch-threads", type=cli.positive_int, default=1, help="torch CPU threads")
    ap.add_argument(
        "--tensorboard", type=cli.output_dir, default=None, help="TensorBoard log folder (needs the [train] extra)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return cli.run(ap, _main, argv)


def _brake_age(text: str) -> dict:
    """``"0,0.9,5"`` -> RandomBrakeAge arguments (checked by the wrapper itself)."""
    from brake_env.wrappers import RandomBrakeAge

    parts = [p.strip() for p in str(text).split(",")]
    try:
        low, high, every = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise IndexError
    except (IndexError, ValueError):
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH,EVERY (e.g. 0,0.9,5), got {text!r}") from None
    try:
        RandomBrakeAge.check_args(low, high, every)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return {"low": low, "high": high, "every": every}


def _apply_config(args) -> dict:
    """Fill the settings a ``--config`` gives (an explicit flag that contradicts it is an error) and the
    defaults of the rest; returns the algorithm hyperparameters of the config."""
    given = {
        "algo": "PPO",
        "action_mode": "slip",
        "env": "v1",
        "n_envs": 64,
        "history": None,
        "health_obs": False,
        "brake_age": None,
    }
    hyper: dict = {}
    if args.config is not None:
        from .agent_config import load_config

        try:
            cfg = load_config(args.config)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        from_cfg = {"algo": cfg.algo, "action_mode": cfg.action_mode, "env": cfg.env, "n_envs": cfg.n_envs}
        from_cfg["history"] = cfg.history
        from_cfg["health_obs"], from_cfg["brake_age"] = cfg.health_obs, cfg.brake_age
        for k, v in from_cfg.items():
            mine = getattr(args, k)
            if k == "health_obs" and mine is not None and mine != v:
                raise cli.UsageError(f"--{'' if mine else 'no-'}health-obs contradicts --config {cfg.name}")
            if mine is not None and v is not None and mine != v:
                raise cli.UsageError(f"--{k.replace('_', '-')} {mine} contradicts --config {cfg.name} ({v})")
            given[k] = v if v is not None else given[k]
        if args.normalize is not None and args.normalize != cfg.normalize:
            raise cli.UsageError(f"--normalize/--no-normalize contradicts --config {cfg.name}")
        args.normalize = cfg.normalize
        if args.timesteps is None and not args.resume:
            args.timesteps = cfg.timesteps
        hyper = dict(cfg.hyperparams)
        if "gamma" in hyper:
            g = float(hyper.pop("gamma"))
            if args.gamma is not None and args.gamma != g:
                raise cli.UsageError(f"--gamma {args.gamma} contradicts --config {cfg.name} ({g})")
            args.gamma = g
    if args.gamma is None:
        args.gamma = 0.99
    for k, v in given.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    return hyper


RESUME_FLAGS = {
    "algo": "algo",
    "action_mode": "action_mode",
    "n_envs": "n_envs",
    "seed": "seed",
    "env": "env",
    "gamma": "gamma",
    "wear_weight": "wear_weight",
    "normalize": "normalize",
    "history": "history",
    "split": "split",
    "health_obs": "health_obs",
    "brake_age": "brake_age",
    "vec": "vec_env",
    "checkpoint_every": "checkpoint_every",
    "eval_every": "eval_every",
    "tensorboard": "tensorboard",
}
"""The training flags a ``--resume`` takes from the checkpoint (flag dest: settings key)."""


def _check_resume(args) -> None:
    """``--resume`` continues the checkpoint's training: a flag the command line gives (not a
    default) that contradicts the checkpoint's settings, a ``--timesteps`` below its target, or a
    ``--config`` of other settings is a ``UsageError``."""
    ck = args.out / CHECKPOINT_DIR
    try:
        meta = read_model_meta(ck / "model.zip")
    except ValueError as exc:
        raise cli.UsageError(f"--resume: {exc}") from None
    if not meta or not isinstance(meta.get("settings"), dict):
        raise cli.UsageError(f"--resume: {ck}/model.json is not a brake-train checkpoint (no settings)")
    s = dict(meta["settings"])
    s.setdefault("env", "v0")  # (checkpoints from before v1 trained v0)
    given = getattr(args, "_given", set())
    hint = "drop it to resume, or pass --overwrite (without --resume) to train afresh"

    def show(v) -> str:
        return json.dumps(v) if isinstance(v, (dict, list, bool)) or v is None else str(v)

    for dest, key in RESUME_FLAGS.items():
        if dest not in given:
            continue
        mine = getattr(args, dest)
        if dest == "vec" and mine == "auto":
            continue
        mine = str(mine) if dest == "tensorboard" and mine is not None else mine
        if json.loads(json.dumps(mine)) != s.get(key):
            flag = "--" + dest.replace("_", "-")
            raise cli.UsageError(
                f"{flag} {show(mine)} contradicts the checkpoint in {ck} ({key} {show(s.get(key))}); {hint}"
            )
    if "timesteps" in given and args.timesteps < int(s["timesteps"]):
        raise cli.UsageError(
            f"--timesteps {args.timesteps} is below the checkpoint's target ({s['timesteps']} steps; --timesteps "
            f"may only raise it); {hint}"
        )
    if "config" in given:
        from .agent_config import load_config

        try:
            cfg = load_config(args.config)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        want = {"algo": cfg.algo.upper(), "action_mode": cfg.action_mode, "env": cfg.env, "n_envs": cfg.n_envs,
                "normalize": cfg.normalize, "gamma": float(cfg.hyperparams.get("gamma", 0.99)),
                "hyperparams": {k: v for k, v in cfg.hyperparams.items() if k != "gamma"}, "history": cfg.history,
                "health_obs": bool(cfg.health_obs), "brake_age": cfg.brake_age}  # fmt: skip
        want = json.loads(json.dumps(want))
        diff = [f"{k} {show(s.get(k))} there, {show(v)} in it" for k, v in want.items() if s.get(k) != v]
        if diff:
            raise cli.UsageError(f"--config {cfg.name} contradicts the checkpoint in {ck} ({'; '.join(diff)}); {hint}")


def _main(args) -> int:
    if args.resume and args.overwrite:
        raise cli.UsageError("--resume and --overwrite exclude each other")
    try:
        check_lock_free(args.out / CHECKPOINT_DIR)  # (a training running there: say so first)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    if args.resume and (args.out / CHECKPOINT_DIR / "model.json").exists():
        _check_resume(args)
    hyper = _apply_config(args)
    if args.checkpoint_every < 0:
        raise cli.UsageError("--checkpoint-every must be >= 0")
    if args.eval_every < 0:
        raise cli.UsageError("--eval-every must be >= 0")
    if args.resume and not (args.out / CHECKPOINT_DIR / "model.json").exists():
        raise cli.UsageError(f"--resume: no unfinished training in {args.out} (no {CHECKPOINT_DIR}/model.json)")
    if not args.resume and not args.overwrite:
        if (args.out / "model.zip").exists():
            raise cli.UsageError(f"{args.out} already holds a model: pass --overwrite to replace it, or another --out")
        if (args.out / CHECKPOINT_DIR).exists():
            raise cli.UsageError(f"{args.out} holds an unfinished training: --resume it, or pass --overwrite")
    try:
        meta = train(
            args.algo,
            args.timesteps if args.resume or args.timesteps is not None else default_timesteps(args),
            args.n_envs,
            args.seed,
            args.out,
            args.action_mode,
            args.wear_weight,
            progress=not args.no_progress,
            torch_threads=args.torch_threads,
            vec=args.vec,
            gamma=args.gamma,
            normalize=(args.env == "v1") if args.normalize is None else args.normalize,
            checkpoint_every=args.checkpoint_every,
            resume=args.resume,
            tensorboard=args.tensorboard,
            env=args.env,
            history=args.history,
            split=args.split,
            hyperparams=hyper,
            eval_every=args.eval_every,
            health_obs=args.health_obs,
            brake_age=args.brake_age,
        )
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    except Interrupted as exc:  # (the command that ran, resumed: its evaluation settings too)
        again = cli.command(args, add=("--resume",), drop=("--overwrite",))
        msg = str(exc).rsplit("; continue with: ", 1)
        raise Interrupted(f"{msg[0]}; continue with: {again}" if len(msg) == 2 else msg[0]) from None
    try:
        agent, agent_sum = evaluate(str(args.out / "model.zip"), args.scenarios, args.seed, split=meta["split"])
        pid, pid_sum = evaluate("pid", args.scenarios, args.seed, env=meta["env"])
    except KeyboardInterrupt:
        raise Interrupted(
            f"training complete, the model is saved in {args.out / 'model.zip'}; its evaluation against the PID "
            f"was not written (brake-eval --policy {shlex.quote(str(args.out / 'model.zip'))} evaluates it)"
        ) from None
    rows = []
    for name, sm in (("PID (reference)", pid_sum), (f"{meta['algo']} ({meta['action_mode']})", agent_sum)):
        rows.append({"policy": name, **sm})
    cols = [
        ("policy", "policy", ""),
        ("n_stopped", "stopped", "d"),
        ("n_locked", "locked", "d"),
        ("mean_stopping_distance_m", "mean distance of stopped [m]", ".1f"),
        ("mean_stopping_time_s", "mean time of stopped [s]", ".2f"),
        ("mean_slip_rmse", "slip RMSE", ".4f"),
        ("mean_life_used_pct", "life used/landing [%]", ".3f"),
        ("mean_return", "mean return", ".3f"),
    ]
    print(markdown_table(rows, cols))
    write_json(
        args.out / "evaluation.json",
        {"meta": meta, "agent": {"records": agent, "summary": agent_sum}, "pid": {"records": pid, "summary": pid_sum}},
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
