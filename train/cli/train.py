"""``brake train``: train a Stable-Baselines3 agent as the anti-skid controller, then benchmark it.

The command line only; the work is :mod:`train.training`."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path

from brake_env import cli
from brake_env.cli import Interrupted
from brake_env.files import check_lock_free, write_json
from brake_env.params import WEAR_PRICINGS
from brake_env.splits import SPLITS

from ..algos import SB3_ALGOS, canonical_algo
from ..envs import ACTION_MODES, ENV_VERSIONS, SIM_OPTIONS
from ..evaluation import evaluate
from ..outputs import markdown_table
from ..policies.sb3 import read_model_meta
from ..training import CHECKPOINT_DIR, RESUME_FLAGS, train

DEFAULT_RECIPES = {"direct": "ppo_direct"}
"""The shipped configuration whose steps and hyperparameters ``brake train`` uses, without a
``--config``, for PPO in this action mode on v1 (also with ``--health-obs`` or ``--brake-age``):
the tuned direct-current recipe (docs/benchmark.md), so that the defaults reproduce it."""


def default_recipe(args):
    """The :class:`~train.agent_config.AgentConfig` of :data:`DEFAULT_RECIPES` that applies to these
    arguments (no ``--config``, PPO, v1), or None."""
    from ..agent_config import load_config

    name = DEFAULT_RECIPES.get(args.action_mode)
    if args.config is not None or name is None or (args.algo or "PPO") != "PPO" or (args.env or "v1") != "v1":
        return None
    return load_config(name)


def default_timesteps(args) -> int:
    """The steps of the default recipe (:func:`default_recipe`), 1M otherwise."""
    recipe = default_recipe(args)
    return recipe.timesteps if recipe is not None else 1_000_000


def build_parser(prog: str = "brake train") -> argparse.ArgumentParser:
    """The command line of ``brake train``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument(
        "--algo",
        default=None,
        type=canonical_algo,
        choices=SB3_ALGOS,
        help="algorithm, any case, '_' or '-' (default PPO; SBX-SAC, SBX-TQC, SBX-CROSSQ, SBX-PPO: SBX's JAX "
        "implementations, the [sbx] extra)",
    )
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
    ap.add_argument(
        "--wear-weight", type=float, default=None, help="reward weight of the wear cost (env default: v1 0.2, v0 0.1)"
    )
    ap.add_argument(
        "--wear-pricing",
        choices=WEAR_PRICINGS,
        default=None,
        help="how the reward prices brake wear: fixed (the env's default: the same at every age) or remaining "
        "(by the remaining life: x gamma_f / (gamma_f - gamma) at touchdown, at most 20)",
    )
    ap.add_argument(
        "--current-rise-rate",
        type=float,
        default=None,
        metavar="A_PER_S",
        help="apply-rate limit of the servo current, A/s: each control period's current at most this x 0.01 s "
        "above the last (releases unlimited; the PID rises at most 0.038 A/s); recorded in model.json and "
        "applied when the model is evaluated (default: none)",
    )
    ap.add_argument(
        "--lock-penalty-per-speed",
        type=float,
        default=None,
        metavar="C",
        help="reward: a lock costs the env's lock penalty + C x the aircraft speed at the lock, m/s (default 0)",
    )
    ap.add_argument(
        "--lock-min-speed",
        type=float,
        default=None,
        metavar="M_PER_S",
        help="training envs only: a lock counts (ends the landing, costs its penalty) above this aircraft speed, "
        "m/s, instead of the task's 3; validation and evaluation keep the task's criterion",
    )
    ap.add_argument(
        "--lock-slip",
        type=float,
        default=None,
        metavar="SLIP",
        help="training envs only: a lock counts from this true slip, in (0, 1], instead of the task's 0.9; "
        "validation and evaluation keep the task's criterion",
    )
    ap.add_argument("--out", type=cli.output_dir, default=Path("results/agent"), help="output folder")
    ap.add_argument("--scenarios", type=cli.scenario_list, default="all", help="evaluation scenarios after training")
    ap.add_argument(
        "--vec",
        default="auto",
        choices=["auto", "batched", "dummy"],
        help="batched: the compiled SB3 adapter (every configuration: action modes, --brake-age, --health-obs; "
        "the default); dummy: a DummyVecEnv of wrapped single envs (the same trajectories, slower)",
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
        help="evaluate on the validation landings every N steps (never the test scenarios: train.validation; "
        "logged under val/, the best model saved to OUT/best/, the time to a usable anti-skid in model.json; 0: never)",
    )
    ap.add_argument(
        "--edge-check",
        action="store_true",
        help="model selection also flies the edge set (every runway family's own Burckhardt set under 12 drawn "
        "aircraft, at the 3 wears: 288 landings, never a test scenario; train.validation.edge_check) on each "
        "validation pass with every validation landing usable, and ranks those passes by it; needs --eval-every "
        "(brake benchmark's trainings always do)",
    )
    ap.add_argument(
        "--val-landings",
        type=cli.positive_int,
        default=32,
        help="validation landings per wear state (reset seeds 200000+j, each on a new, a mid-life and a worn brake)",
    )
    ap.add_argument(
        "--health-obs",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="health-aware agent: append the HUMS monitor's [RUL, mu_b estimate] of the last landing to the "
        "observation (monitor.HUMSWrapper(health_obs=True); on the batched adapter)",
    )
    ap.add_argument(
        "--brake-age",
        type=_brake_age,
        default=None,
        help="LOW,HIGH,EVERY: train on brakes of random age, a brake at life fraction ~U[LOW, HIGH] installed "
        "every EVERY landings (brake_env.wrappers.RandomBrakeAge; on the batched adapter), e.g. 0,0.9,5",
    )
    ap.add_argument(
        "--cost-limit",
        type=_nonneg_float("--cost-limit"),
        default=None,
        metavar="C",
        help="constrained training (PPO-Lagrangian, train.lagrangian): keep the mean safety cost per landing "
        "(locks + overruns + seconds above slip 0.3, info['cost']) at most C; on-policy algorithms",
    )
    ap.add_argument(
        "--lagrangian-lr",
        type=_nonneg_float("--lagrangian-lr", positive=True),
        default=None,
        help="dual learning rate of lambda per rollout (default 0.05; needs --cost-limit)",
    )
    ap.add_argument(
        "--lagrangian-init",
        type=_nonneg_float("--lagrangian-init"),
        default=None,
        help="initial Lagrange multiplier lambda (default 0; needs --cost-limit)",
    )
    ap.add_argument("--resume", action="store_true", help="continue the unfinished training in --out")
    ap.add_argument("--overwrite", action="store_true", help="replace a model already in --out")
    ap.add_argument("--torch-threads", type=cli.positive_int, default=1, help="torch CPU threads")
    ap.add_argument(
        "--tensorboard", type=cli.output_dir, default=None, help="TensorBoard log folder (needs the [train] extra)"
    )
    ap.add_argument(
        "--wandb",
        metavar="PROJECT",
        default=None,
        help="track the training in this Weights & Biases project: TensorBoard scalars (implies --tensorboard, "
        "default OUT/tensorboard), landing metrics, settings, final evaluation; WANDB_MODE=offline keeps it on disk",
    )
    ap.add_argument("--wandb-entity", default=None, help="W&B entity (user or team; default: W&B's)")
    ap.add_argument("--wandb-group", default=None, help="W&B run group (e.g. one per configuration)")
    ap.add_argument("--wandb-tags", type=_tags, default=(), help="W&B run tags, comma-separated")
    ap.add_argument(
        "--wandb-mode", choices=["online", "offline", "disabled"], default=None, help="W&B mode (default: WANDB_MODE)"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def _nonneg_float(flag: str, positive: bool = False):
    """An argparse type: a finite float >= 0 (> 0 with ``positive``)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
            raise argparse.ArgumentTypeError(f"expected a finite number {'> 0' if positive else '>= 0'}, got {text!r}")
        return v

    parse.__name__ = flag.lstrip("-").replace("-", "_")  # (argparse names the type in some messages)
    return parse


def _tags(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in str(text).split(",") if t.strip())


def _wandb_options(args):
    """The ``--wandb*`` flags as :class:`train.tracking.WandbOptions` (None without ``--wandb``)."""
    extra = [f for f in ("wandb_entity", "wandb_group", "wandb_tags", "wandb_mode") if f in getattr(args, "_given", ())]
    if args.wandb is None:
        if extra:
            raise cli.UsageError(f"--{extra[0].replace('_', '-')} needs --wandb PROJECT")
        return None
    from ..tracking import WandbOptions, require_wandb

    cli.require_extra("tensorboard", "--wandb (it syncs the TensorBoard log)")
    try:
        require_wandb()
        return WandbOptions(
            args.wandb, args.wandb_entity, args.wandb_group, tuple(args.wandb_tags), mode=args.wandb_mode
        )
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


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
    defaults of the rest (the :func:`default_recipe` where one applies); returns the algorithm
    hyperparameters of the config or recipe."""
    given = {
        "algo": "PPO",
        "action_mode": "slip",
        "env": "v1",
        "n_envs": 64,
        "history": None,
        "wear_pricing": None,
        "current_rise_rate": None,
        "lock_penalty_per_speed": None,
        "lock_min_speed": None,
        "lock_slip": None,
        "health_obs": False,
        "brake_age": None,
    }
    hyper: dict = {}
    n_envs_flag = args.n_envs
    if args.config is not None:
        from ..agent_config import load_config

        try:
            cfg = load_config(args.config)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        from_cfg = {"algo": cfg.algo, "action_mode": cfg.action_mode, "env": cfg.env, "n_envs": cfg.n_envs}
        from_cfg["history"], from_cfg["wear_pricing"] = cfg.history, cfg.wear_pricing
        for key in SIM_OPTIONS:
            from_cfg[key] = getattr(cfg, key)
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
    for k, v in given.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    recipe = default_recipe(args)
    if recipe is not None:  # the tuned recipe's settings, each one an explicit flag may override
        hyper = dict(recipe.hyperparams)
        g = float(hyper.pop("gamma", 0.99))
        args.gamma = g if args.gamma is None else args.gamma
        args.n_envs = recipe.n_envs if n_envs_flag is None else n_envs_flag
        for key in SIM_OPTIONS:  # (its env options too: the recipe trains with them)
            if getattr(args, key) is None:
                setattr(args, key, getattr(recipe, key))
        if args.n_envs != recipe.n_envs:  # its rollout is sized for its envs: the kit's rule sizes another
            hyper.pop("n_steps", None)
            hyper.pop("batch_size", None)
    if args.gamma is None:
        args.gamma = 0.99
    return hyper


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
        raise cli.UsageError(f"--resume: {ck}/model.json is not a brake train checkpoint (no settings)")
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
        from ..agent_config import load_config

        try:
            cfg = load_config(args.config)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        want = {"algo": canonical_algo(cfg.algo), "action_mode": cfg.action_mode, "env": cfg.env, "n_envs": cfg.n_envs,
                "normalize": cfg.normalize, "gamma": float(cfg.hyperparams.get("gamma", 0.99)),
                "hyperparams": {k: v for k, v in cfg.hyperparams.items() if k != "gamma"}, "history": cfg.history,
                "wear_pricing": cfg.wear_pricing, **{k: getattr(cfg, k) for k in SIM_OPTIONS},
                "health_obs": bool(cfg.health_obs), "brake_age": cfg.brake_age}  # fmt: skip
        want = json.loads(json.dumps(want))
        diff = [f"{k} {show(s.get(k))} there, {show(v)} in it" for k, v in want.items() if s.get(k) != v]
        if diff:
            raise cli.UsageError(f"--config {cfg.name} contradicts the checkpoint in {ck} ({'; '.join(diff)}); {hint}")


def _main(args) -> int:
    from ..tracking import session

    with session(_wandb_options(args)) as tracker:
        return _run(args, tracker)


def _run(args, tracker) -> int:
    if args.resume and args.overwrite:
        raise cli.UsageError("--resume and --overwrite exclude each other")
    if args.tensorboard is not None:
        cli.require_extra("tensorboard", "--tensorboard")
    try:
        check_lock_free(args.out / CHECKPOINT_DIR)  # (a training running there: say so first)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    if args.resume and (args.out / CHECKPOINT_DIR / "model.json").exists():
        _check_resume(args)
    hyper = _apply_config(args)
    from brake_env.params import check_sim_option

    for key in SIM_OPTIONS:
        try:
            check_sim_option(key, getattr(args, key))
        except ValueError as exc:
            raise cli.UsageError(f"--{key.replace('_', '-')}: {exc}") from None
    if args.cost_limit is None and not args.resume:
        for flag, v in (("--lagrangian-lr", args.lagrangian_lr), ("--lagrangian-init", args.lagrangian_init)):
            if v is not None:
                raise cli.UsageError(f"{flag} needs --cost-limit C (a constrained training)")
    if args.checkpoint_every < 0:
        raise cli.UsageError("--checkpoint-every must be >= 0")
    if args.eval_every < 0:
        raise cli.UsageError("--eval-every must be >= 0")
    if args.edge_check and args.eval_every == 0 and not args.resume:
        raise cli.UsageError("--edge-check ranks the validation passes: it needs --eval-every N > 0")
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
            wear_pricing=args.wear_pricing,
            current_rise_rate=args.current_rise_rate,
            lock_penalty_per_speed=args.lock_penalty_per_speed,
            lock_min_speed=args.lock_min_speed,
            lock_slip=args.lock_slip,
            split=args.split,
            hyperparams=hyper,
            eval_every=args.eval_every,
            val_landings=args.val_landings,
            health_obs=args.health_obs,
            brake_age=args.brake_age,
            tracker=tracker,
            cost_limit=args.cost_limit,
            lagrangian_lr=args.lagrangian_lr,
            lagrangian_init=args.lagrangian_init,
            edge_check=args.edge_check,
        )
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    except Interrupted as exc:  # (the command that ran, resumed: its evaluation settings too)
        again = cli.command(args, add=("--resume",), drop=("--overwrite",))
        msg = str(exc).rsplit("; continue with: ", 1)
        raise Interrupted(f"{msg[0]}; continue with: {again}" if len(msg) == 2 else msg[0]) from None
    best_meta = read_model_meta(args.out / "best" / "model.zip") if meta.get("eval_history") else None
    edge = ((best_meta or {}).get("validation") or {}).get("edge")
    if edge:
        print(f"edge check: best/ ({best_meta.get('num_timesteps')} steps) usable on {edge['usable_rate']:.3f} of "
              f"{edge['landings']} edge landings", file=sys.stderr)  # fmt: skip
    # the model to use: best/, the checkpoint the validation landings chose (what brake benchmark judges),
    # else the final model (a training without a validation pass)
    judged = args.out / "best" / "model.zip" if best_meta is not None else args.out / "model.zip"
    print(f"the model to use: {judged}" + (" (chosen on the validation landings)" if best_meta else ""),
          file=sys.stderr)  # fmt: skip
    try:
        agent, agent_sum = evaluate(str(judged), args.scenarios, args.seed, split=meta["split"])
        pid, pid_sum = evaluate("pid", args.scenarios, args.seed, env=meta["env"])
    except KeyboardInterrupt:
        raise Interrupted(
            f"training complete, the model to use is {judged}; its evaluation against the PID "
            f"was not written (brake eval --policy {shlex.quote(str(judged))} evaluates it)"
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
    if meta["settings"].get("cost_limit") is not None:  # (a constrained training: the cost it was held to)
        cols.append(("mean_cost", "mean cost", ".3f"))
    print(markdown_table(rows, cols))
    if tracker is not None:
        tracker.summary({"final": {"agent": agent_sum, "pid": pid_sum}})
        tracker.summary({k: meta[k] for k in ("num_timesteps", "train_seconds", "steps_per_second")})
    write_json(
        args.out / "evaluation.json",
        {
            "meta": meta,
            "model": str(judged),
            "agent": {"records": agent, "summary": agent_sum},
            "pid": {"records": pid, "summary": pid_sum},
        },  # fmt: skip
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
