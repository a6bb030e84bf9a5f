"""Deprecated, removed in 0.5: ``python -m train.seeds_report`` is ``brake report seeds``."""

from ._moved import moved

__getattr__, main = moved("train.seeds_report", ("train.reports.seeds",), "train.reports.seeds", "brake report seeds")

if __name__ == "__main__":
    raise SystemExit(main())
