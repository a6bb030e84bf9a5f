"""Deprecated, removed in 0.5: ``python -m train.sensor_fit`` is ``brake fit sensors``."""

from ._moved import moved

__getattr__, main = moved("train.sensor_fit", ("train.fit.sensors",), "train.fit.sensors", "brake fit sensors")

if __name__ == "__main__":
    raise SystemExit(main())
