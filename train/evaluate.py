"""Deprecated, removed in 0.5: now :mod:`train.evaluation` and ``brake eval``."""

from ._moved import moved

__getattr__, main = moved("train.evaluate", ("train.evaluation", "train.cli.eval"), "train.cli.eval", "brake eval")

if __name__ == "__main__":
    raise SystemExit(main())
