"""The degradation profiles of a brake and the shipped calibration constants they come from.

A module of its own so that the fault library (:mod:`brake_env.faults`) and the wear state
(:mod:`brake_env.wear`, which re-exports these names) can both use it without importing each other.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any


@lru_cache(maxsize=1)
def calibration() -> dict[str, Any]:
    """The shipped calibration constants (see ``scripts/calibrate.py``)."""
    text = resources.files("brake_env").joinpath("data/calibration.json").read_text()
    return json.loads(text)


@dataclass(frozen=True)
class DegradationProfile:
    """How a brake degrades over its life.

    Attributes:
        name: ``"nominal"`` or ``"faulty"`` (or a user name).
        onset_landing: the fault acts on landings after this one (paper 4.3: after
            the 50th manoeuvre); ``None`` for a healthy brake.
        wear_multiplier: factor on the true Archard wear rate after the onset
            (material lost faster, paper 4.3).
        mu_drop_per_landing: extra fall of the mu_b level per landing after onset
            ("the friction coefficient at the start of each maneuver falls faster
            than its nominal trend", spec 4).
        mu_drop_max: cap of that extra fall.
    """

    name: str
    onset_landing: int | None = None
    wear_multiplier: float = 1.0
    mu_drop_per_landing: float = 0.0
    mu_drop_max: float = 0.0

    def landings_after_onset(self, landing: int) -> int:
        """How many landings (1-based ``landing`` included) the fault has acted on."""
        if self.onset_landing is None:
            return 0
        return max(0, landing - self.onset_landing)

    def wear_rate(self, landing: int) -> float:
        """Wear-rate multiplier for the 1-based ``landing``."""
        return self.wear_multiplier if self.landings_after_onset(landing) > 0 else 1.0

    def mu_drop(self, landing: int) -> float:
        """Extra fall of the mu_b level for the 1-based ``landing``."""
        return min(self.mu_drop_max, self.mu_drop_per_landing * self.landings_after_onset(landing))


def profile(name: str | DegradationProfile) -> DegradationProfile:
    """The named degradation profile (``"nominal"`` or ``"faulty"``), from the calibration."""
    if isinstance(name, DegradationProfile):
        return name
    cal = calibration()
    if name == "nominal":
        return DegradationProfile("nominal")
    if name == "faulty":
        f = cal["faulty"]
        return DegradationProfile(
            "faulty",
            onset_landing=int(f["onset_landing"]),
            wear_multiplier=float(f["wear_multiplier"]),
            mu_drop_per_landing=float(f["mu_drop_per_landing"]),
            mu_drop_max=float(f["mu_drop_max"]),
        )
    raise ValueError(f"unknown degradation profile {name!r}; expected 'nominal' or 'faulty'")


PROFILE_NAMES = ("nominal", "faulty")
