"""Deprecated, removed in 0.5: ``train.lifetime``
is now :mod:`train.lives` (one life), :mod:`train.montecarlo` and ``brake life``.
"""

from ._moved import moved

__getattr__, main = moved(
    "train.lifetime",
    ("train.lives", "train.montecarlo"),
    "train.cli.life:legacy_main",
    "brake life one` or `brake life monte-carlo K",
)

if __name__ == "__main__":
    raise SystemExit(main())
