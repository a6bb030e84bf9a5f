"""Brake wear state that persists across landings, and the degradation profiles.

The true wear is the Archard metric of paper eq. (8), gamma = sum P_b omega R_eff dt,
accumulated from the *true* pressure and wheel speed and multiplied by the
profile's wear-rate multiplier (1 for a healthy brake). End of life is
gamma >= gamma_f. ``gamma_f`` and the faulty multiplier are calibration
constants produced by ``scripts/calibrate.py`` into ``data/calibration.json``.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from .degradation import PROFILE_NAMES, DegradationProfile, calibration, profile  # re-exported
from .files import atomic_write_text, read_json_file
from .params import BrakeParams

STATE_FORMAT = "aircraft-brake-gym/brake-state"
STATE_VERSION = 4
"""Version 2 added ``interrupted``, version 3 the tire (``tire_wear``, ``tire_landings``,
``tire_locks``, ``tire_replacements``), version 4 ``faults``. Older files are migrated on load: 0
interrupted landings for version 1, a new tire for versions 1 and 2 (their tire history was not
recorded), no fault for versions 1 to 3."""

_TIRE_FIELDS = {"tire_wear": 0.0, "tire_landings": 0, "tire_locks": 0, "tire_replacements": 0}

MAX_LANDINGS = 10**7
"""Upper bound of a brake's landing counter (a brake lives a few hundred landings)."""


@dataclass(frozen=True)
class BrakeState:
    """The persistent state of one brake, carried from landing to landing.

    Attributes:
        gamma: true Archard wear metric (paper eq. 8, fault multiplier included), Pa m.
        gamma_f: end-of-life threshold of this brake, Pa m (default: the calibration).
        landings: landings flown so far, interrupted ones included.
        energy: cumulative true brake energy c_e, J.
        profile: degradation profile name.
        interrupted: how many of those landings were cut short (truncated by a wrapper,
            ``reset()`` mid-landing, a vector env's ``reset_mask``); their wear is in ``gamma``.
        tire_wear: tread worn off the wheel's current tire, fraction of the usable tread
            (:mod:`brake_env.tire`); the tire is replaced at the next reset once it reaches 1.
        tire_landings: landings flown on the current tire.
        tire_locks: lock events of the current tire (landings with a locked wheel: flat-spot risk).
        tire_replacements: tires worn out and replaced during this brake's life.
        faults: the :mod:`brake_env.faults` installed on this wheel (``FaultSet.spec``; "" none).
    """

    gamma: float = 0.0
    gamma_f: float = None  # type: ignore[assignment]  # None -> the calibrated value
    landings: int = 0
    energy: float = 0.0
    profile: str = "nominal"
    interrupted: int = 0
    tire_wear: float = 0.0
    tire_landings: int = 0
    tire_locks: int = 0
    tire_replacements: int = 0
    faults: str = ""

    def __post_init__(self) -> None:
        if self.gamma_f is None:
            object.__setattr__(self, "gamma_f", float(calibration()["gamma_f"]))
        _validate(self)

    @classmethod
    def new(cls, profile: str = "nominal") -> BrakeState:
        """A brand-new brake with the calibrated gamma_f."""
        return cls(profile=profile)

    @property
    def wear_fraction(self) -> float:
        """gamma / gamma_f, 0 for a new brake, >= 1 when worn out."""
        return self.gamma / self.gamma_f

    @property
    def rul(self) -> float:
        """True remaining useful life, (gamma_f - gamma)/gamma_f clipped to [0, 1] (paper eq. 9)."""
        return min(1.0, max(0.0, 1.0 - self.wear_fraction))

    @property
    def worn_out(self) -> bool:
        return self.gamma >= self.gamma_f

    @property
    def tire_worn_out(self) -> bool:
        return self.tire_wear >= 1.0

    @classmethod
    def at_wear_fraction(cls, fraction: float, profile: str = "nominal") -> BrakeState:
        """A brake ``fraction`` of the way through a nominal life (``fraction`` in [0, 1)).

        gamma = fraction gamma_f (so the mu_b level follows its nominal trend at that wear),
        and the landings, energy and tire are those of an average nominal history under the
        PID: round(fraction x 303) landings, each with the calibrated mean brake energy and
        1/250 of a tire (tires replaced every 250 landings). The degradation profile's fault,
        if any, acts from the onset landing on, as for a brake flown there.
        """
        from .tire import tire_calibration

        if isinstance(fraction, (bool, np.bool_)) or not isinstance(fraction, (int, float, np.integer, np.floating)):
            raise ValueError(f"wear_fraction must be a number in [0, 1), got {fraction!r}")
        fraction = float(fraction)
        if not (0.0 <= fraction < 1.0):
            raise ValueError(f"wear_fraction must be in [0, 1) (a worn-out brake is replaced), got {fraction}")
        cal, tcal = calibration(), tire_calibration()
        landings = int(round(fraction * float(cal["target_nominal_life"])))
        life = int(tcal["tire_life_landings"])
        return cls(
            gamma=fraction * float(cal["gamma_f"]),
            landings=landings,
            energy=landings * float(tcal["brake_energy_per_landing_J"]),
            profile=profile,
            tire_wear=(landings % life) / life,
            tire_landings=landings % life,
            tire_replacements=landings // life,
        )

    def with_new_tire(self) -> BrakeState:
        """The same brake with its worn tire replaced."""
        return replace(self, tire_wear=0.0, tire_landings=0, tire_locks=0, tire_replacements=self.tire_replacements + 1)

    def after_landing(
        self,
        d_gamma: float,
        d_energy: float,
        interrupted: bool = False,
        d_tire: float = 0.0,
        lock_event: bool = False,
    ) -> BrakeState:
        """The state after one more landing with the given increments (``interrupted``: cut short;
        ``d_tire``: tread wear fraction; ``lock_event``: the wheel locked)."""
        return replace(
            self,
            gamma=self.gamma + d_gamma,
            landings=self.landings + 1,
            energy=self.energy + d_energy,
            interrupted=self.interrupted + int(interrupted),
            tire_wear=self.tire_wear + d_tire,
            tire_landings=self.tire_landings + 1,
            tire_locks=self.tire_locks + int(lock_event),
        )

    def to_dict(self) -> dict[str, Any]:
        return {"format": STATE_FORMAT, "version": STATE_VERSION, **asdict(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> BrakeState:
        """Rebuild a state from :meth:`to_dict` output; raises ``ValueError`` if it is corrupt."""
        if not isinstance(data, dict):
            raise ValueError(f"brake state must be a mapping, got {type(data).__name__}")
        if data.get("format") != STATE_FORMAT:
            raise ValueError(f"not a brake state (format {data.get('format')!r}, expected {STATE_FORMAT!r})")
        version = data.get("version")
        if isinstance(version, bool) or version not in (1, 2, 3, STATE_VERSION):
            raise ValueError(f"unsupported brake state version {version!r} (this build reads 1 to {STATE_VERSION})")
        if version == 1:  # migration: version 1 had no interrupted-landing counter
            data = {**data, "interrupted": 0}
        if version in (1, 2):  # migration: no tire before version 3 (a new tire)
            data = {**data, **{k: v for k, v in _TIRE_FIELDS.items() if k not in data}, "version": STATE_VERSION}
        if version in (1, 2, 3):  # migration: no faults before version 4
            data = {**data, "faults": data.get("faults", ""), "version": STATE_VERSION}
        fields = {"gamma", "gamma_f", "landings", "energy", "profile", "interrupted", "faults", *_TIRE_FIELDS}
        missing = fields - data.keys()
        extra = data.keys() - fields - {"format", "version"}
        if missing or extra:
            raise ValueError(f"corrupt brake state: missing {sorted(missing)}, unexpected {sorted(extra)}")
        try:
            return cls(
                gamma=_number(data["gamma"], "gamma"),
                gamma_f=_number(data["gamma_f"], "gamma_f"),
                landings=_integer(data["landings"], "landings"),
                energy=_number(data["energy"], "energy"),
                profile=_string(data["profile"], "profile"),
                interrupted=_integer(data["interrupted"], "interrupted"),
                tire_wear=_number(data["tire_wear"], "tire_wear"),
                tire_landings=_integer(data["tire_landings"], "tire_landings"),
                tire_locks=_integer(data["tire_locks"], "tire_locks"),
                tire_replacements=_integer(data["tire_replacements"], "tire_replacements"),
                faults=_string(data["faults"], "faults"),
            )
        except (TypeError, ValueError, OverflowError) as exc:
            raise ValueError(f"corrupt brake state: {exc}") from None

    def save(self, path: str | Path) -> None:
        """Write the state to a versioned JSON file, atomically: a failed save leaves the old file intact."""
        atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> BrakeState:
        """Read a state written by :meth:`save` (version 1 files are migrated).

        Raises:
            ValueError: the file is missing, a folder, unreadable, not UTF-8 JSON, or not a valid
                brake state.
        """
        data = read_json_file(path, "brake state")
        try:
            return cls.from_dict(data)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None


def _number(x: Any, name: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise TypeError(f"{name} must be a number, got {x!r}")
    return float(x)


def _integer(x: Any, name: str) -> int:
    if isinstance(x, bool) or not isinstance(x, int):
        raise TypeError(f"{name} must be an integer, got {x!r}")
    return x


def _string(x: Any, name: str) -> str:
    if not isinstance(x, str):
        raise TypeError(f"{name} must be a string, got {x!r}")
    return x


def _validate(s: BrakeState) -> None:
    for name in ("gamma", "gamma_f", "energy", "tire_wear"):
        v = getattr(s, name)
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"{name} must be a number, got {v!r}")
        try:
            object.__setattr__(s, name, float(v))
        except OverflowError:
            raise ValueError(f"{name} must be finite, got {v!r}") from None
    if not isinstance(s.profile, str):
        raise ValueError(f"profile must be a string, got {s.profile!r}")
    if not (math.isfinite(s.gamma) and s.gamma >= 0.0):
        raise ValueError(f"gamma must be finite and >= 0, got {s.gamma}")
    if not (math.isfinite(s.gamma_f) and s.gamma_f > 0.0):
        raise ValueError(f"gamma_f must be finite and > 0, got {s.gamma_f}")
    for name in ("landings", "interrupted", "tire_landings", "tire_locks", "tire_replacements"):
        v = getattr(s, name)
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name} must be an integer, got {v!r}")
        if not 0 <= v <= MAX_LANDINGS:
            raise ValueError(f"{name} must be in [0, {MAX_LANDINGS}], got {v}")
        object.__setattr__(s, name, int(v))
    if s.interrupted > s.landings:
        raise ValueError(f"interrupted ({s.interrupted}) cannot exceed landings ({s.landings})")
    if not (math.isfinite(s.tire_wear) and s.tire_wear >= 0.0):
        raise ValueError(f"tire_wear must be finite and >= 0, got {s.tire_wear}")
    if s.tire_locks > s.tire_landings:
        raise ValueError(f"tire_locks ({s.tire_locks}) cannot exceed tire_landings ({s.tire_landings})")
    if not (math.isfinite(s.energy) and s.energy >= 0.0):
        raise ValueError(f"energy must be finite and >= 0, got {s.energy}")
    if s.profile not in PROFILE_NAMES:
        raise ValueError(f"unknown degradation profile {s.profile!r}; expected one of {PROFILE_NAMES}")
    if not isinstance(s.faults, str):
        raise ValueError(f"faults must be a fault spec string, got {s.faults!r}")
    if s.faults:  # (what depends on the simulator's settings is checked where it is installed: the env's reset)
        _check_faults(s.faults, s.profile)


@lru_cache(maxsize=256)
def _check_faults(spec: str, profile_name: str) -> None:
    """``ValueError`` unless ``spec`` is a valid fault spec that can act on a brake of the profile
    (cached: a brake state is rebuilt after every landing with the same faults)."""
    from .faults import parse_faults

    try:
        parse_faults(spec).degradation(profile(profile_name))
    except ValueError as exc:
        raise ValueError(f"faults: {exc}") from None


def landing_mu_level(brake: BrakeParams, state: BrakeState, prof: DegradationProfile, scatter: float) -> float:
    """mu_b level of the next landing: nominal trend at the current wear, fault drop, scatter.

    ``scatter`` is a standard-normal draw from the env's generator.
    """
    landing = state.landings + 1
    return brake.mu_level(state.wear_fraction) - prof.mu_drop(landing) + brake.mu_landing_scatter * scatter
