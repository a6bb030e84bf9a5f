"""Deprecated, removed in 0.5: ``python -m train.quality`` is ``brake report quality``."""

from ._moved import moved

__getattr__, main = moved("train.quality", ("train.reports.quality",), "train.reports.quality", "brake report quality")

if __name__ == "__main__":
    raise SystemExit(main())
