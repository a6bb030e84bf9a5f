"""Deprecated, removed in 0.5: ``python -m train.reward_table`` is ``brake report rewards``."""

from ._moved import moved

__getattr__, main = moved(
    "train.reward_table", ("train.reports.rewards",), "train.reports.rewards", "brake report rewards"
)

if __name__ == "__main__":
    raise SystemExit(main())
