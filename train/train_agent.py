"""Deprecated, removed in 0.5: now :mod:`train.training` and ``brake train``."""

from ._moved import moved

__getattr__, main = moved("train.train_agent", ("train.training", "train.cli.train"), "train.cli.train", "brake train")

if __name__ == "__main__":
    raise SystemExit(main())
