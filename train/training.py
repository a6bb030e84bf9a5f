"""The library of ``brake train``: train a Stable-Baselines3 agent as the anti-skid controller, then benchmark it.

The agent trains on ``AircraftBrake-v1`` by default (``--env v0`` for v0): landings drawn from
the training distribution of the split (``--split``, default ``v1``: randomized mass and
runway friction, the paper's 32 scenarios kept for the test), with persistent brake and tire
wear (each sub-env flies its brake landing after landing), in one of the
action modes ``direct`` (servo current; trained on the compiled batched
adapter :class:`train.sb3_vec.BrakeSB3VecEnv`), ``slip`` (the agent sets the PID's
slip reference) or ``residual`` (the agent corrects the PID). At the end the
model is saved (``model.zip`` + ``model.json``) and evaluated with
``brake eval``'s procedure against the reference PID on every scenario; the
comparison is written as JSON and printed as a markdown table.
"""

from __future__ import annotations

import inspect
import shlex
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from brake_env.cli import Interrupted
from brake_env.files import atomic_open, log_lock, write_json
from brake_env.params import check_sim_option

from .agent_config import MAX_N_ENVS
from .algos import OFF_POLICY_ALGOS, ROLLOUT_ALGOS, SB3_ALGOS, algo_class, canonical_algo, no_log_folder, policy_name
from .envs import ACTION_MODES, TRAINING_LOCK_OPTIONS, check_env_version, make_env
from .policies.sb3 import read_model_meta


def _progress_callback(total: int):
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class TqdmCallback(BaseCallback):
        def _on_training_start(self) -> None:
            self.bar = tqdm(
                total=trained_steps(self.model, total), initial=self.num_timesteps, unit="step", desc="brake train",
                file=sys.stderr,
            )  # fmt: skip

        def _on_step(self) -> bool:
            self.bar.n = self.num_timesteps
            self.bar.refresh() if self.num_timesteps % 2048 < self.training_env.num_envs else None
            return True

        def _on_training_end(self) -> None:
            self.bar.n = self.num_timesteps
            self.bar.close()

    return TqdmCallback()


def trained_steps(model, total: int) -> int:
    """The env steps ``model.learn(total)`` takes: SB3 stops at the first whole collection that
    reaches ``total`` (a PPO rollout of ``n_steps`` x ``n_envs``; an off-policy algorithm's
    ``train_freq`` steps of every env), so the progress bar ends where the training does."""
    n = int(getattr(getattr(model, "env", None), "num_envs", 1) or 1)
    unit = n
    if hasattr(model, "n_steps") and not hasattr(model, "train_freq"):
        unit = int(model.n_steps) * n
    else:
        freq = getattr(model, "train_freq", None)
        if freq is not None and getattr(getattr(freq, "unit", None), "value", "step") == "step":
            unit = int(freq.frequency) * n
    return -(-int(total) // unit) * unit


CHECKPOINT_DIR = "checkpoint"
"""Sub-folder of ``--out`` holding the resumable state of an unfinished training."""


def _check_hyper(algo: str, timesteps: int, n_envs: int, gamma: float, torch_threads: int, vec: str, mode: str):
    if canonical_algo(algo) not in SB3_ALGOS:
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


def _make_venv(settings: dict):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .validation import env_kwargs as _env_kwargs

    env_kwargs = _env_kwargs(settings)
    for key in TRAINING_LOCK_OPTIONS:  # (the training envs only: validation keeps the task's criterion)
        if settings.get(key) is not None:
            env_kwargs[key] = settings[key]
    env = settings.get("env", "v0")  # checkpoints from before v1 trained v0
    n, seed, mode = settings["n_envs"], settings["seed"], settings["action_mode"]
    wrap = {"health_obs": bool(settings.get("health_obs")), "brake_age": settings.get("brake_age")}
    if settings["vec_env"] == "batched":
        from train.sb3_vec import BrakeSB3VecEnv

        age = {} if wrap["brake_age"] is None else {"brake_age": wrap["brake_age"]}
        venv = BrakeSB3VecEnv(
            n, seed=seed, version=int(env[1:]), action_mode=mode, health_obs=wrap["health_obs"], **age, **env_kwargs
        )
        venv = VecMonitor(venv)
    else:
        venv = make_vec_env(lambda: make_env(mode, env, **wrap, **env_kwargs), n_envs=n, seed=seed)  # Monitor-wrapped
    if settings.get("cost_limit") is not None:  # inside VecNormalize: it normalizes the penalized reward
        from .lagrangian import LagrangianReward

        venv = LagrangianReward(venv, float(settings.get("lagrangian_init") or 0.0))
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
    wear_pricing: str | None = None,
    current_rise_rate: float | None = None,
    lock_penalty_per_speed: float | None = None,
    lock_min_speed: float | None = None,
    lock_slip: float | None = None,
    health_obs: bool = False,
    brake_age: dict | None = None,
    val_landings: int = 32,
    on_validation: Callable[[dict], bool] | None = None,
    tracker=None,
    cost_limit: float | None = None,
    lagrangian_lr: float | None = None,
    lagrangian_init: float | None = None,
    edge_check: bool = False,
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

    ``edge_check``: every validation pass with all validation landings usable also flies the edge
    set (:func:`train.validation.edge_check`), and ``best/`` is chosen by
    :func:`train.validation.selection_key`; needs ``eval_every``.

    ``lock_min_speed``, ``lock_slip``: a lock criterion of the training envs only (a stricter one
    trains a margin against locks); the validation passes, the edge set and every evaluation keep
    the task's (3 m/s, 0.9).

    ``tracker``: a :class:`train.tracking.WandbRun` (``brake train --wandb``), started when training
    starts, syncing the TensorBoard log (``out/tensorboard`` unless the settings name one).

    ``cost_limit``: constrained training, the PPO-Lagrangian of :mod:`train.lagrangian` with this
    budget of safety cost per landing (``lagrangian_lr``: the dual learning rate, default
    :data:`train.lagrangian.DEFAULT_LR`; ``lagrangian_init``: the initial lambda, default 0); on-policy
    algorithms only. Lambda is checkpointed with the training env and recorded in ``model.json``
    (``lagrangian``).
    """
    import pickle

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
            vec = "batched"  # (every configuration runs on the batched adapter; dummy: the wrapped single envs)
        settings = {
            "algo": canonical_algo(algo),
            "timesteps": timesteps,
            "n_envs": n_envs,
            "seed": seed,
            "action_mode": action_mode,
            "wear_weight": wear_weight,
            "wear_pricing": wear_pricing,
            "current_rise_rate": check_sim_option("current_rise_rate", current_rise_rate),
            "lock_penalty_per_speed": check_sim_option("lock_penalty_per_speed", lock_penalty_per_speed),
            "lock_min_speed": check_sim_option("lock_min_speed", lock_min_speed),
            "lock_slip": check_sim_option("lock_slip", lock_slip),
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
            "val_landings": int(val_landings),
            "health_obs": bool(health_obs),
            "brake_age": None if brake_age is None else dict(brake_age),
            "edge_check": bool(edge_check),
            "edge_landings": _edge_landings() if edge_check else None,
            **_lagrangian_settings(cost_limit, lagrangian_lr, lagrangian_init),
        }
    s = settings
    if tracker is not None and s.get("tensorboard") is None:
        s["tensorboard"] = str(out / "tensorboard")  # (what W&B syncs)
    _check_hyper(
        s["algo"],
        s["timesteps"],
        s["n_envs"],
        s["gamma"],
        torch_threads,
        s["vec_env"],
        s["action_mode"],
    )
    if s.get("edge_check") and not s.get("eval_every"):
        raise ValueError("edge_check orders the validation passes: it needs eval_every > 0")
    if s.get("cost_limit") is not None:
        from .lagrangian import LAGRANGIAN_ALGOS

        if s["algo"] not in LAGRANGIAN_ALGOS:
            raise ValueError(f"cost_limit (PPO-Lagrangian) needs an on-policy algorithm {LAGRANGIAN_ALGOS}, "
                             f"got {s['algo']}")  # fmt: skip
    import torch  # (after the checks: a bad setting is refused before PyTorch and SB3 load)
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    torch.set_num_threads(torch_threads)
    cls = algo_class(s["algo"])
    off_policy = s["algo"] in OFF_POLICY_ALGOS
    if resume:
        try:
            with (ck / "env.pkl").open("rb") as f:
                saved_env = pickle.load(f)
        except Exception as exc:  # (missing, truncated, foreign: pickle raises many kinds)
            raise ValueError(
                f"{ck / 'env.pkl'}: the checkpoint's training env cannot be read ({type(exc).__name__}: {exc}); "
                "the checkpoint is incomplete: pass --overwrite (without --resume) to train afresh"
            ) from None
        if not (isinstance(saved_env, dict) and {"wrappers", "base"} <= set(saved_env)):
            raise ValueError(f"{ck / 'env.pkl'} is not a brake train checkpoint's env: --overwrite trains afresh")
        venv = _env_restore(_make_venv(s), saved_env)
        model = cls.load(ck / "model.zip", env=venv, device="cpu")
        if tracker is not None:
            model.tensorboard_log = s["tensorboard"]  # (a checkpoint trained without TensorBoard)
        if off_policy:
            model.load_replay_buffer(ck / "replay_buffer.pkl")
    else:
        venv = _make_venv(s)
        kw = {}
        if s["algo"] in ROLLOUT_ALGOS:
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
        except (TypeError, AssertionError) as exc:  # (SBX and SB3 assert some of their settings)
            raise ValueError(f"{s['algo']} does not take these hyperparameters: {exc}") from None
    from .optim import use_foreach

    use_foreach(model)  # the same updates, bit for bit, faster (train/optim.py); after a load too
    lagrangian = None
    if s.get("cost_limit") is not None:  # (lambda itself lives in the env's LagrangianReward: env.pkl on resume)
        from .lagrangian import LagrangianCallback

        lagrangian = LagrangianCallback(venv, s["cost_limit"], s["lagrangian_lr"])
        if resume and isinstance(meta_ck.get("lagrangian"), dict):
            lagrangian.last_episode_cost = meta_ck["lagrangian"].get("last_episode_cost")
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
            "current_rise_rate": s.get("current_rise_rate"),  # (the agent's output path: evaluation applies it)
            "status": status,
            "num_timesteps": int(model.num_timesteps),
            "train_seconds": wall,
            "steps_per_second": (model.num_timesteps - done_before) / wall if wall > 0 else None,
            "settings": s,
        }
        if lagrangian is not None:
            m["lagrangian"] = lagrangian.state()
        return m

    t0 = time.perf_counter()

    evaluator = None

    def save_checkpoint() -> None:
        m = meta("checkpoint", time.perf_counter() - t0)
        if evaluator is not None:
            m["validation_state"] = evaluator.state()
        _save_model_files(ck, model, venv, m, off_policy, True)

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

    from .callbacks import LandingMetricsCallback, ValidationEvalCallback
    from .validation import edge_vec_env, validation_vec_env

    callbacks = [Checkpoints(s["checkpoint_every"]), LandingMetricsCallback()]
    if lagrangian is not None:
        callbacks.append(lagrangian)
    if s.get("eval_every"):

        def save_best() -> None:
            m = meta("best", time.perf_counter() - t0)
            m["validation"] = evaluator.history[-1]
            _save_model_files(out / "best", model, venv, m, off_policy, False)

        n_val = int(s.get("val_landings", 32))
        edge_env = edge_vec_env(s, s["edge_landings"]) if s.get("edge_check") else None
        evaluator = ValidationEvalCallback(
            validation_vec_env(s, n_val), s["eval_every"], save_best, n_val, on_result=on_validation,
            edge_env=edge_env, edge_split=s.get("split") or ("v1" if s.get("env") == "v1" else "paper32"),
            edge_landings=s.get("edge_landings"),
        )  # fmt: skip
        if resume:
            evaluator.restore(meta_ck.get("validation_state"))
        callbacks.append(evaluator)
    if progress:
        callbacks.append(_progress_callback(s["timesteps"]))
    tb_log_name = f"{s['algo']}_{s['action_mode']}_seed{s['seed']}"
    if tracker is not None:
        from brake_env import __version__

        from .tracking import model_hyperparams, tensorboard_run_dir

        config = {**s, "kit_version": __version__, "algo_params": model_hyperparams(model)}
        config.pop("wandb_run", None)
        s["wandb_run"] = tracker.start(
            config, tensorboard_run_dir(s["tensorboard"], tb_log_name), out, s.get("wandb_run")
        )
    no_log_folder(model)
    if remaining > 0:
        # Ctrl-C saves a checkpoint; only the main thread may handle signals (a Ray Tune trial
        # trains in a worker thread, where Tune itself handles the stop)
        main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
        again = f"brake train --resume --out {shlex.quote(str(out))}"
        try:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                reset_num_timesteps=False,
                tb_log_name=tb_log_name,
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
    final = meta("stopped" if evaluator is not None and evaluator.stopped else "complete", wall)
    if evaluator is not None:
        from .validation import VALIDATION_LANDINGS, VALIDATION_SEED_BASE, VALIDATION_WEAR

        final["eval_history"] = evaluator.history  # the periodic validation evaluations (never the test split)
        final["validation"] = {
            "seed_base": VALIDATION_SEED_BASE,
            "landings": s.get("val_landings", VALIDATION_LANDINGS),
            "wear": list(VALIDATION_WEAR),
        }
        if s.get("edge_check"):
            from .validation import EDGE_SEED_BASE

            final["validation"]["edge"] = {"seed_base": EDGE_SEED_BASE, "per_family": s["edge_landings"],
                                           "landings": None if edge_env is None else edge_env.num_envs}  # fmt: skip
        final["time_to_usable"] = evaluator.first_usable  # None: no validation pass had every landing usable
    _save_model_files(out, model, venv, final, off_policy, False)
    if ck.exists():
        shutil.rmtree(ck)
    return final


def _edge_landings() -> int:
    from . import validation

    return int(validation.EDGE_LANDINGS)


def _lagrangian_settings(cost_limit: float | None, lr: float | None, init: float | None) -> dict:
    """The settings of a constrained training (all None without ``cost_limit``); ``ValueError`` for
    bad values or a learning rate / initial lambda without a cost limit."""
    if cost_limit is None:
        for name, v in (("lagrangian_lr", lr), ("lagrangian_init", init)):
            if v is not None:
                raise ValueError(f"{name} needs cost_limit (a constrained training)")
        return {"cost_limit": None, "lagrangian_lr": None, "lagrangian_init": None}
    from .lagrangian import DEFAULT_LR, check_lagrangian

    lr = DEFAULT_LR if lr is None else lr
    init = 0.0 if init is None else init
    check_lagrangian(cost_limit, lr, init)
    return {"cost_limit": float(cost_limit), "lagrangian_lr": float(lr), "lagrangian_init": float(init)}


train.__doc__ = _train.__doc__
train.__signature__ = inspect.signature(_train)  # type: ignore[attr-defined]


def train_config(
    cfg_path: str,
    seed: int,
    out: str,
    timesteps: int | None,
    overrides: dict | None = None,
    eval_every: int = 0,
    val_landings: int = 32,
    on_validation: Callable[[dict], bool] | None = None,
    edge_check: bool = False,
) -> str:
    """Train seed ``seed`` of an agent configuration (:func:`train.agent_config.load_config`) into
    ``out`` without a progress bar (a benchmark worker, a Tune trial); returns the model path.
    ``edge_check``: model selection also ranks by the edge set (:func:`train.validation.edge_check`;
    a benchmark's trainings).
    ``overrides``: hyperparameters (and ``n_envs``) replacing the configuration's (a sweep's trial).
    ``eval_every``/``val_landings``/``on_validation``: the periodic validation of :func:`train`
    (``on_validation(score)`` returning False stops training there: a pruned trial)."""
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
        wear_pricing=cfg.wear_pricing,
        current_rise_rate=cfg.current_rise_rate,
        lock_penalty_per_speed=cfg.lock_penalty_per_speed,
        lock_min_speed=cfg.lock_min_speed,
        lock_slip=cfg.lock_slip,
        hyperparams={k: v for k, v in hp.items() if k != "gamma"},
        eval_every=eval_every,
        val_landings=val_landings,
        on_validation=on_validation,
        health_obs=cfg.health_obs,
        brake_age=cfg.brake_age,
        edge_check=edge_check and bool(eval_every),
    )
    return str(Path(out) / "model.zip")


RESUME_FLAGS = {
    "algo": "algo",
    "action_mode": "action_mode",
    "n_envs": "n_envs",
    "seed": "seed",
    "env": "env",
    "gamma": "gamma",
    "wear_weight": "wear_weight",
    "wear_pricing": "wear_pricing",
    "current_rise_rate": "current_rise_rate",
    "lock_penalty_per_speed": "lock_penalty_per_speed",
    "lock_min_speed": "lock_min_speed",
    "lock_slip": "lock_slip",
    "normalize": "normalize",
    "history": "history",
    "split": "split",
    "health_obs": "health_obs",
    "brake_age": "brake_age",
    "vec": "vec_env",
    "checkpoint_every": "checkpoint_every",
    "eval_every": "eval_every",
    "val_landings": "val_landings",
    "edge_check": "edge_check",
    "tensorboard": "tensorboard",
    "cost_limit": "cost_limit",
    "lagrangian_lr": "lagrangian_lr",
    "lagrangian_init": "lagrangian_init",
}
"""The training flags a ``--resume`` takes from the checkpoint (flag dest: settings key)."""
