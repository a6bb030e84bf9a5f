"""Deprecated, removed in 0.5: ``python -m train.render`` is ``brake render``."""

from ._moved import moved

__getattr__, main = moved("train.render", ("train.cli.render",), "train.cli.render", "brake render")

if __name__ == "__main__":
    raise SystemExit(main())
