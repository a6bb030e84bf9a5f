"""Deprecated, removed in 0.5: ``python -m train.benchmark_table`` is ``brake report benchmark``."""

from ._moved import moved

__getattr__, main = moved(
    "train.benchmark_table", ("train.reports.benchmark",), "train.reports.benchmark", "brake report benchmark"
)

if __name__ == "__main__":
    raise SystemExit(main())
