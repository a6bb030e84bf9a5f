"""Deprecated, removed in 0.5: ``python -m train.prognostics_fit`` is ``brake fit prognostics``."""

from ._moved import moved

__getattr__, main = moved(
    "train.prognostics_fit", ("train.fit.prognostics",), "train.fit.prognostics", "brake fit prognostics"
)

if __name__ == "__main__":
    raise SystemExit(main())
