"""``brake speed``: speed of the env, the batched vector env, the SB3 adapter and the fast paths.

The command line only; the work is :mod:`train.speed`."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import asdict

from brake_env import cli
from brake_env.files import write_json

from ..speed import SECTIONS, Figure, machine_info, markdown_table

NOT_QUICK = ("ray", "validation")
"""Sections ``--quick`` leaves out unless named in ``--only``: starting a local Ray instance, and
two full validation passes, are most of their quick rows (tests check both elsewhere)."""


def build_parser(prog: str = "brake speed") -> argparse.ArgumentParser:
    """The command line of ``brake speed``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--json", metavar="PATH", type=cli.output_file, help="also write the figures as JSON")
    quick = "tiny measurements, no lifetimes, no SBX, Ray or validation rows: a smoke test"
    ap.add_argument("--quick", action="store_true", help=quick)
    ap.add_argument("--only", nargs="+", choices=sorted(SECTIONS), help="run only these sections (default: all)")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), lambda args: _run(args, argv), argv)


def _run(args, argv: list[str] | None) -> int:
    # (cli.parser set OMP_WAIT_POLICY, brake_env.threads.configure_threads, before any OpenMP runtime starts)
    only = set(args.only or ())
    if args.quick and "sbx" in only:
        raise cli.UsageError("--only sbx: --quick measures no SBX row (compiling the JAX updates is most of a short "
                             "run); drop --quick")  # fmt: skip
    for name, feature in (("sbx", "sbx"), ("ray", "ray")):
        if name in only:  # (asked for by name: a missing extra is an error, not a skipped row)
            cli.require_extra(feature, f"--only {name}")
    figs: list[Figure] = []
    for name, fn in SECTIONS.items():
        if args.only and name not in args.only:
            continue
        if args.quick and name in NOT_QUICK and not args.only:
            print(f"[{name}: skipped by --quick (brake speed --quick --only {name} runs it)]", file=sys.stderr)
            continue
        t0 = time.perf_counter()
        new = fn(args.quick)
        figs.extend(new)
        print(f"[{name}: {time.perf_counter() - t0:.1f} s]", file=sys.stderr, flush=True)
    machine = machine_info()  # after the runs: torch's OpenMP must not start before numba's
    print(
        f"Machine: {machine['cpu']}, {machine['cores']} cores, numba {machine['numba']} "
        f"({machine['numba_threading_layer']}, {machine['numba_threads']} threads), torch {machine['torch']} "
        f"({machine['torch_threads']} threads), Python {machine['python']}"
    )
    print()
    print(markdown_table(figs))
    if args.json:
        doc = {
            "machine": machine,
            "command": "brake speed " + " ".join(argv if argv is not None else sys.argv[1:]),
            "quick": args.quick,
            "results": [asdict(f) for f in figs],
        }
        write_json(args.json, doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
