"""``brake faults``: every fault of the fault library over K seeds, the monitor judged on each.

The command line only; the work is :mod:`train.fault_study`."""

from __future__ import annotations

import argparse
from pathlib import Path

from brake_env import cli
from brake_env.faults import FAULT_NAMES

from ..fault_study import COLUMNS, WINDOW, _base, _parts, fault_spec, run
from ..outputs import markdown_table


def build_parser(prog: str = "brake faults") -> argparse.ArgumentParser:
    """The command line of ``brake faults``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--seeds", type=cli.positive_int, default=50, help="lives per fault (seeds 0..K-1; default 50)")
    ap.add_argument(
        "--faults", default="all", help="comma-separated fault names (default: every fault, unless --fault is given)"
    )
    ap.add_argument(
        "--fault",
        action="append",
        type=cli.fault_arg,  # (NAME:key=value,... or @file.json holding one fault)
        default=[],
        metavar="NAME:key=value,...",
        help="a fault with its own magnitudes, in the standard scenario (repeatable), e.g. pressure_bias:bias=-5e5",
    )
    ap.add_argument("--window-end", type=cli.positive_int, default=80, help="last landing of the short lives")
    ap.add_argument("--out", type=cli.output_dir, default=Path("results/faults"), help="output folder")
    cli.add_processes(ap)
    cli.add_backend(ap)
    ap.add_argument(
        "--lanes",
        type=cli.positive_int,
        default=None,
        help="lives each worker flies at once in lockstep (default 16; 1: one by one; the same lives)",
    )
    ap.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the lives and results of another run in --out (without it, another configuration is refused)",
    )
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--show", type=Path, default=None, metavar="DIR", help="print the table of a finished run in DIR")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


def _main(args) -> int:
    cli.check_backend_args(args)
    if args.show is not None:
        from brake_env.files import read_json_file

        from ..fault_study import check_results

        path = args.show / "faults.json"
        try:
            doc = read_json_file(path, "brake faults results")
        except ValueError as exc:
            raise cli.UsageError(f"--show: {exc}") from None
        why = check_results(doc)
        if why is not None:
            raise cli.UsageError(f"--show: {path}: {why}")
        print(markdown_table(doc["faults"], COLUMNS))
        return 0
    names = list(FAULT_NAMES) if args.faults == "all" else [f.strip() for f in args.faults.split(",") if f.strip()]
    if args.fault and args.faults == "all":
        names = []
    for spec in args.fault:
        try:
            from brake_env.faults import parse_faults

            parse_faults(fault_spec(spec))
        except ValueError as exc:
            raise cli.UsageError(f"--fault {spec}: {exc}") from None
        names.append(spec)
    bad = [n for n in names if any(_base(p).strip() not in FAULT_NAMES for p in _parts(n))]
    if bad:
        raise cli.UsageError(f"unknown fault(s) {bad}; expected some of {', '.join(FAULT_NAMES)}")
    for n in names:
        try:
            fault_spec(n)
        except ValueError as exc:
            raise cli.UsageError(f"{n}: {exc}") from None
    if args.window_end < WINDOW[1] + 1:
        raise cli.UsageError(f"--window-end must be after the fault window (> {WINDOW[1]})")
    names = list(dict.fromkeys(["nominal", *names]))  # (a fault given twice is one fault)
    try:
        doc = run(names, args.seeds, args.out, args.processes, args.window_end, not args.no_progress, args.backend,
                  args.address, args.lanes, args.overwrite)  # fmt: skip
    except ValueError as exc:  # another run's log in --out, a log being written, a bad line in it
        raise cli.UsageError(str(exc)) from None
    except cli.Interrupted as exc:
        raise cli.Interrupted(f"{exc}; continue with: {cli.command(args, drop=('--overwrite',))}") from None
    print(markdown_table(doc["faults"], COLUMNS))
    print(f"\n{args.seeds} lives per fault, wall {doc['wall_s']:.0f} s; written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
