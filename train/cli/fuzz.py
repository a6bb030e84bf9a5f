"""``brake fuzz --steps N``: fuzz the env and assert its invariants.

The command line only; the work is :mod:`train.fuzzing`."""

from __future__ import annotations

import argparse
import sys

from brake_env import cli

from ..fuzzing import InvariantError, fuzz, fuzz_faults


def build_parser(prog: str = "brake fuzz") -> argparse.ArgumentParser:
    """The command line of ``brake fuzz``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--steps", type=cli.positive_int, default=1_000_000, help="env steps (all sub-envs together)")
    cli.add_seed(ap, help="seed of every random choice")
    ap.add_argument(
        "--max-time", type=cli.positive_float, default=60.0, help="landing time limit, s (short: more landings)"
    )
    ap.add_argument("--progress", action="store_true", help="print progress to stderr")
    ap.add_argument("--version", type=int, choices=[0, 1], default=0, help="env version (1: the v1 task)")
    ap.add_argument(
        "--fault-specs",
        type=cli.nonneg_int,
        default=100,
        metavar="K",
        help="random fault specs to parse, install and fly afterwards (0: none)",
    )
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _run, argv)


def _run(args) -> int:
    try:
        c = fuzz(args.steps, args.seed, args.max_time, args.progress, args.version)
        f = fuzz_faults(args.fault_specs, args.seed, version=args.version) if args.fault_specs else None
    except InvariantError as exc:
        print(f"invariant violated: {exc}", file=sys.stderr)
        return 1
    print(
        f"{c['steps']:,} env steps, {c['landings']} landings ended, {c['interrupted']} cut short, "
        f"{c['replaced']} brakes replaced, {c['bad_actions_rejected']} non-finite actions rejected: "
        f"all invariants hold ({c['seconds']:.1f} s)"
    )
    if f is not None:
        print(
            f"{f['specs']} fault specs: {f['rejected']} rejected, {f['refused_installs']} refused at install, "
            f"{f['landings']} landings flown ({f['sensor_faults']} sensor-fault reports, {f['invalid']} invalid): "
            "a clear error or a valid result, and the env stayed usable"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
