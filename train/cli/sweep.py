"""``brake sweep``: a hyperparameter search of an agent configuration, ranked on validation landings.

``--search tpe`` (default): an Optuna study (TPE, pruning on the intermediate validation scores,
SQLite, resumable: :mod:`train.tuning`); ``--search random``: random search as Ray Tune trials
(:mod:`train.sweeps`). The command line only."""

from __future__ import annotations

import argparse
import sys

from brake_env import cli

from ..sweeps import METRICS, parse_param, sweep, sweep_markdown
from ..tuning import PRUNERS


def build_parser(prog: str = "brake sweep") -> argparse.ArgumentParser:
    """The command line of ``brake sweep``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--agent", required=True, help="a shipped configuration (ppo_slip, ...) or an RL Zoo YAML")
    ap.add_argument(
        "--param",
        action="append",
        required=True,
        metavar="NAME=DIST",
        help="a hyperparameter and its distribution: loguniform:LOW:HIGH, uniform:LOW:HIGH, int:LOW:HIGH or "
        "choice:A,B,... (repeat for several)",
    )
    ap.add_argument("--samples", type=cli.positive_int, default=8, help="trials (default 8)")
    ap.add_argument("--timesteps", type=cli.positive_int, default=None, help="training steps per trial")
    cli.add_seed(ap, 0, help="seed of the trial sampler and of every trial's training")
    ap.add_argument("--metric", choices=METRICS, default="val_return", help="what ranks the trials")
    ap.add_argument("--landings", type=cli.positive_int, default=32, help="validation landings per wear")
    ap.add_argument(
        "--search",
        choices=("tpe", "random"),
        default="tpe",
        help="tpe: an Optuna study in OUT/study.db (TPE sampler, pruning; default); random: random search on Ray Tune",
    )
    ap.add_argument("--pruner", choices=PRUNERS, default="median", help="(tpe) what stops a trial behind the others")
    ap.add_argument(
        "--reports",
        type=cli.positive_int,
        default=4,
        help="(tpe) validation evaluations per trial, each reported to the pruner (default 4)",
    )
    ap.add_argument("--workers", type=cli.positive_int, default=2, help="(random) trials at a time")
    ap.add_argument("--address", default=None, help="Ray cluster (default: a local Ray instance)")
    ap.add_argument("--storage", default=None, help="Tune storage every node reaches (NFS path, s3://...)")
    ap.add_argument("--out", type=cli.output_dir, required=True, help="output folder (resumes what is in it)")
    ap.add_argument("--overwrite", action="store_true", help="replace another sweep's trials in --out")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


def _main(args) -> int:
    if args.search == "tpe":
        cli.require_extra("tune", "brake sweep --search tpe")
    else:
        cli.require_extra("ray", "brake sweep --search random (Ray Tune)")
    try:
        space = dict(parse_param(p) for p in args.param)
        if args.search == "tpe":
            from ..tuning import study

            given = getattr(args, "_given", set())
            for flag in ("workers", "address", "storage"):
                if flag in given:
                    raise ValueError(f"--{flag} is for --search random (the Ray Tune sweep); a TPE study runs here")
            doc = study(args.agent, space, args.samples, args.out, args.timesteps, args.seed, args.metric,
                        args.landings, args.reports, args.pruner,
                        log=lambda m: print(m, file=sys.stderr), overwrite=args.overwrite)  # fmt: skip
        else:
            doc = sweep(args.agent, space, args.samples, args.out, args.timesteps, args.seed, args.metric,
                        args.landings, args.workers, args.address, args.storage,
                        log=lambda m: print(m, file=sys.stderr), overwrite=args.overwrite)  # fmt: skip
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    except cli.Interrupted as exc:
        raise cli.Interrupted(f"{exc}; continue with: {cli.command(args, drop=('--overwrite',))}") from None
    print(sweep_markdown(doc))
    print(f"\nwritten to {args.out} ({doc['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
