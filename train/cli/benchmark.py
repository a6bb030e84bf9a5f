"""``brake benchmark``: one agent configuration through the kit's evaluation protocol.

``--models DIR``: the policies of seeds trained elsewhere (``seed<k>.zip|.pt|.ts|.onnx|.py`` or
``seed<k>/``) instead of training. The command line only; the work is :mod:`train.protocol`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from brake_env import cli

from ..protocol import CLASSICAL, SELECT, run_benchmark, summary_markdown


def build_parser(prog: str = "brake benchmark") -> argparse.ArgumentParser:
    """The command line of ``brake benchmark``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument(
        "--agent",
        required=True,
        help="pid, a shipped configuration (ppo_direct, ...) or an RL Zoo YAML; with --models, the agent's name",
    )
    ap.add_argument(
        "--models",
        type=Path,
        default=None,
        help="folder of externally trained policies, one per training seed: seed<k>.zip|.pt|.ts|.onnx|.py or seed<k>/",
    )
    ap.add_argument("--seeds", type=cli.positive_int, default=None, help="training (or evaluation) seeds; 5 if not set")
    ap.add_argument("--episodes", type=cli.positive_int, default=2, help="evaluation episodes per scenario and seed")
    ap.add_argument("--wear", default="0,0.5,0.9", help="brake life fractions of the evaluation (default 0,0.5,0.9)")
    ap.add_argument("--workers", type=cli.positive_int, default=2, help="training processes in parallel")
    ap.add_argument("--timesteps", type=cli.positive_int, default=None, help="override the configuration's steps")
    ap.add_argument("--lifetime-landings", type=cli.positive_int, default=None, help="cap the RUL-impact lives")
    ap.add_argument("--no-lifetime", action="store_true", help="skip the RUL-impact lives")
    ap.add_argument(
        "--quick",
        action="store_true",
        help="smoke version: 2 seeds, 2048 steps, 1 episode, new brake, 3-landing lives, fewer bootstrap "
        "samples; a flag given beside it (--seeds, --timesteps, --episodes, --wear, --lifetime-landings) wins",
    )
    ap.add_argument("--out", type=cli.output_dir, required=True, help="output folder (resumes what is in it)")
    ap.add_argument("--overwrite", action="store_true", help="replace another agent's or configuration's run in --out")
    ap.add_argument(
        "--select",
        choices=SELECT,
        default="best",
        help="which model of each trained seed is judged: best, the checkpoint its validation landings chose "
        "(seed<k>/best/; never a test scenario; a seed trained without validation: its final model), or final",
    )
    cli.add_backend(ap)
    ap.add_argument(
        "--storage", default=None, help="with --backend ray: Tune storage every node reaches (NFS path, s3://...)"
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


def _main(args) -> int:
    from ..evaluation import parse_wear

    cli.check_backend_args(args)
    cli.require_extra("benchmark", "brake benchmark")  # (its statistics: before any seed is trained)
    if args.no_lifetime and args.lifetime_landings is not None:
        raise cli.UsageError("--lifetime-landings caps the RUL-impact lives, which --no-lifetime skips: give one")
    if args.models is not None and "workers" in args._given:
        raise cli.UsageError("--workers: training processes, and nothing is trained with --models")
    if args.storage is not None and args.backend != "ray":
        raise cli.UsageError("--storage needs --backend ray")
    if args.models is not None:
        for flag, value in (("--seeds", args.seeds), ("--timesteps", args.timesteps), ("--storage", args.storage)):
            if value is not None:
                raise cli.UsageError(f"{flag}: nothing is trained with --models (the seeds are its seed<k> policies)")
        if args.agent in CLASSICAL:
            raise cli.UsageError(f"--agent {args.agent} is a classical controller; with --models, name the agent")
        if not args.agent.strip() or any(c in args.agent for c in "|\n\r"):
            raise cli.UsageError(f"--agent {args.agent!r}: with --models, a name for the tables (no '|', one line)")
    try:
        wear = parse_wear(args.wear)
        if args.agent not in CLASSICAL and args.models is None:
            from ..agent_config import load_config

            load_config(args.agent)  # a bad configuration fails before any work
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    kw: dict[str, Any] = {
        "episodes": args.episodes,
        "wear": wear,
        "workers": args.workers,
        "timesteps": args.timesteps,
        "lifetime_landings": args.lifetime_landings,
        "lifetime": not args.no_lifetime,
        "backend": args.backend,
        "address": args.address,
        "storage": args.storage,
        "overwrite": args.overwrite,
        "models": args.models,
        "select": args.select,
    }
    seeds = 5 if args.seeds is None else args.seeds
    if args.quick:  # its smoke settings for what the command line leaves unset: an explicit flag wins
        given = args._given
        quick = {"seeds": ("seeds", 2), "episodes": ("episodes", 1), "wear": ("wear", (0.0,)),
                 "timesteps": ("timesteps", 2048), "lifetime_landings": ("lifetime_landings", 3)}  # fmt: skip
        for dest, (key, value) in quick.items():
            if dest in given:
                continue
            if key == "seeds":
                seeds = value  # (with --models: every seed in it)
            else:
                kw[key] = value
        kw.update(reps=200, pi_reps=50)

    def log(msg: str) -> None:
        print(msg, file=sys.stderr)

    try:
        doc = run_benchmark(args.agent, seeds, args.out, log=log, **kw)
    except ValueError as exc:  # e.g. --out holds another run, or another benchmark is writing into it
        raise cli.UsageError(str(exc)) from None
    except cli.Interrupted as exc:
        raise cli.Interrupted(f"{exc}; continue with: {cli.command(args, drop=('--overwrite',))}") from None
    print(summary_markdown(doc))
    print(f"\nwritten to {args.out} ({doc['wall_s']:.0f} s; {doc['wall_s_total']:.0f} s over every run into it)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
