"""Deprecated, removed in 0.5: ``python -m train.adaptive_tune`` is ``brake fit adaptive``."""

from ._moved import moved

__getattr__, main = moved("train.adaptive_tune", ("train.fit.adaptive",), "train.fit.adaptive", "brake fit adaptive")

if __name__ == "__main__":
    raise SystemExit(main())
