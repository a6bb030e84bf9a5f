"""The old programs (``brake-train``, ``brake-eval``, ...), kept for one release: each prints a
one-line notice and runs its ``brake`` command."""

from __future__ import annotations

import sys

from . import COMMANDS, Command

REMOVED_IN = "0.5"

ALIASES: dict[str, tuple[str, ...]] = {
    "brake-train": ("train",),
    "brake-eval": ("eval",),
    "brake-faults": ("faults",),
    "brake-lifetime": ("life",),
    "brake-characterize": ("fit", "characterize"),
    "brake-bench": ("speed",),
    "brake-calibrate": ("fit", "calibrate"),
    "brake-benchmark": ("benchmark",),
    "brake-sweep": ("sweep",),
}
"""Each old program and the ``brake`` command it now is."""


def notice(old: str, new: str) -> str:
    """The one line an alias prints on stderr."""
    return f"{old} is deprecated and will be removed in {REMOVED_IN}: use `{new}`"


def run_alias(old: str, argv: list[str] | None = None) -> int:
    """Run the old program ``old`` with ``argv`` (default: the command line) after its notice."""
    argv = list(sys.argv[1:] if argv is None else argv)
    path = ALIASES[old]
    if old == "brake-lifetime":  # its one command line of both modes: --monte-carlo K is the second
        print(notice(old, "brake life one` or `brake life monte-carlo K"), file=sys.stderr)
        from .life import legacy_main

        return legacy_main(argv)
    print(notice(old, "brake " + " ".join(path)), file=sys.stderr)
    cmd: Command | dict = COMMANDS
    for p in path:
        cmd = cmd[p]  # type: ignore[index]
    return cmd.run(argv)  # type: ignore[union-attr]


def train(argv: list[str] | None = None) -> int:
    return run_alias("brake-train", argv)


def eval(argv: list[str] | None = None) -> int:  # noqa: A001 - the command's name
    return run_alias("brake-eval", argv)


def faults(argv: list[str] | None = None) -> int:
    return run_alias("brake-faults", argv)


def lifetime(argv: list[str] | None = None) -> int:
    return run_alias("brake-lifetime", argv)


def characterize(argv: list[str] | None = None) -> int:
    return run_alias("brake-characterize", argv)


def bench(argv: list[str] | None = None) -> int:
    return run_alias("brake-bench", argv)


def calibrate(argv: list[str] | None = None) -> int:
    return run_alias("brake-calibrate", argv)


def benchmark(argv: list[str] | None = None) -> int:
    return run_alias("brake-benchmark", argv)


def sweep(argv: list[str] | None = None) -> int:
    return run_alias("brake-sweep", argv)
