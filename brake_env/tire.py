"""Tire tread wear: an abrasion law on the slip energy of the contact patch, calibrated in landings.

Law (abrasion proportional to the frictional energy, as in Schallamach's and Archard's wear
laws): the tread a landing removes, as a fraction of the usable tread, is

    d_tire = E_slip / (L_tire E_ref),   E_slip = integral of F_x (v_a - omega r) dt   (J)

with ``E_ref`` the tire slip energy of an average nominal landing under the reference PID (the
32-scenario pool) and ``L_tire`` the tire life in such landings (*assumed* 250: main-wheel
tires of light and trainer aircraft are retreaded or replaced after a few hundred landings).
The tire is worn out when its wear reaches 1 and is replaced at the next reset, like the
brake. A landing whose wheel locks (a lock ending the landing, or a wheel standing still
below the lock speed) counts as a lock event of the tire: the flat-spot risk that tire
inspections look for. Tire wear does not feed back on the physics (radius and friction are
those of a new tire).

``E_ref`` and the family stop times of the v1 sampler are calibration constants produced by
``brake fit task`` into ``brake_env/data/task.json``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from importlib import resources
from typing import Any

TIRE_LIFE_LANDINGS = 250
"""Tire life in average nominal landings under the PID *(assumed, see the module docstring)*."""


_override: list[dict[str, Any]] = []


def tire_calibration() -> dict[str, Any]:
    """The shipped task calibration (``brake_env/data/task.json``, see ``brake fit task``)."""
    return _override[-1] if _override else _shipped()


@lru_cache(maxsize=1)
def _shipped() -> dict[str, Any]:
    text = resources.files("brake_env").joinpath("data/task.json").read_text()
    return json.loads(text)


@contextmanager
def calibration_override(values: dict[str, Any]) -> Iterator[None]:
    """Use ``values`` instead of the shipped task calibration inside the block (the calibrator
    measures energies with provisional constants, before the file exists)."""
    _override.append(values)
    try:
        yield
    finally:
        _override.pop()


def tire_wear_of(slip_energy_J: float) -> float:
    """Tread wear fraction removed by a landing that dissipated ``slip_energy_J`` in the tire."""
    cal = tire_calibration()
    return float(slip_energy_J) / (float(cal["tire_life_landings"]) * float(cal["tire_energy_per_landing_J"]))
