"""``brake life`` for tests written against one command line: ``--monte-carlo K`` among the
arguments runs ``brake life monte-carlo K``, anything else ``brake life one``."""

from __future__ import annotations


def life_main(argv: list[str]) -> int:
    from train.cli.life import main

    argv = list(argv)
    if "--monte-carlo" in argv:
        i = argv.index("--monte-carlo")
        k = argv[i + 1]
        return main(["monte-carlo", k, *argv[:i], *argv[i + 2 :]])
    return main(["one", *argv])
