"""Mutation check of the test suite: does a 5 % error in a defining parameter make a test fail?

    python tools/mutation_check.py [--out docs/mutation.md] [--only NAME ...]

For every mutation of ``tests/mutations.py`` it runs ``pytest -m "not slow"`` with
``BRAKE_MUTATION=NAME`` (and the slow tests too when the fast ones catch nothing), and writes
the table *mutation -> failing tests* as markdown (atomically). It first checks that the
unmutated suite passes. Exit code 0 when every mutation is caught. About 1 minute per mutation
on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))

from mutations import MUTATIONS  # noqa: E402

from brake_env.files import atomic_write_text  # noqa: E402


def run_suite(mutation: str | None, marker: str) -> tuple[int, list[str], float]:
    env = {**os.environ}
    env.pop("BRAKE_MUTATION", None)
    if mutation:
        env["BRAKE_MUTATION"] = mutation
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rf", "-p", "no:cacheprovider", "-m", marker],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
    )
    failed = sorted(set(re.findall(r"^FAILED (\S+)", p.stdout, flags=re.M)))
    return p.returncode, failed, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "mutation.md", help="markdown table")
    ap.add_argument("--only", nargs="+", choices=sorted(MUTATIONS), help="only these mutations")
    args = ap.parse_args(argv)
    rc, failed, wall = run_suite(None, "not slow")
    print(f"unmutated fast suite: exit {rc} in {wall:.0f} s", file=sys.stderr)
    if rc != 0:
        print(f"the unmutated suite fails ({failed}): fix that first", file=sys.stderr)
        return 2
    rows = []
    for name in args.only or list(MUTATIONS):
        rc, failed, wall = run_suite(name, "not slow")
        where = "fast"
        if not failed:
            rc, failed, w2 = run_suite(name, "slow")
            wall += w2
            where = "slow"
        rows.append((name, MUTATIONS[name][0], failed, where))
        print(f"{name}: {len(failed)} failing ({where} suite, {wall:.0f} s)", file=sys.stderr)
    lines = [
        "# Mutation check",
        "",
        "Each row: one deliberate 5 % error (tests/mutations.py) and the tests that fail with it",
        "(`python tools/mutation_check.py`; the slow tests are run only when the fast ones catch nothing).",
        "",
        "| mutation | failing tests | |",
        "|---|---|---|",
    ]
    for _name, what, failed, where in rows:
        shown = ", ".join(f"`{f.split('::')[-1]}`" for f in failed[:6]) + (
            f" and {len(failed) - 6} more" if len(failed) > 6 else ""
        )
        lines.append(f"| {what} | {shown or '**none**'} | {len(failed)} ({where} suite) |")
    caught = sum(bool(f) for _, _, f, _ in rows)
    lines += ["", f"{caught} of {len(rows)} mutations caught."]
    atomic_write_text(args.out, "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if caught == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
