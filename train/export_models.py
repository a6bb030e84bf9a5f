"""Deprecated, removed in 0.5: ``python -m train.export_models`` is ``brake fit models``."""

from ._moved import moved

__getattr__, main = moved("train.export_models", ("train.fit.models",), "train.fit.models", "brake fit models")

if __name__ == "__main__":
    raise SystemExit(main())
