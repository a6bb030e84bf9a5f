"""The fault library: sensor, actuator, brake and runway faults (physics side, no Gymnasium).

Every fault is a small frozen dataclass with an onset, a magnitude in SI units and a physical
meaning. It acts on landings ``onset_landing`` to ``end_landing`` (1-based, inclusive; ``None``:
to the end of the brake's life) and, for the signal-level faults (sensors, leak, stuck or slow
valve), from ``onset_time`` seconds after touchdown within each of those landings.

=================  ====================================================================
Fault              Physical meaning (magnitude, units)
=================  ====================================================================
``SensorBias``     constant offset of one sensor (``bias``: m/s, rad/s or Pa)
``SensorGain``     scale-factor error (``gain``, 1 = healthy)
``SensorDrift``    offset growing from the onset time (``rate``: unit/s)
``SensorStuck``    the sensor repeats its last healthy sample (frozen output)
``SensorDropout``  each sample is missing with ``probability``; the BCU repeats the last one
``SensorSpikes``   each sample jumps by +-``amplitude`` with ``probability``
``SensorNoise``    the sensor's noise standard deviation times ``factor``
``PressureLoss``   a leak: the pressure reaching the brake is (1 - ``loss``) times the command
``SlowValve``      the servo valve's bandwidth times ``factor`` (< 1: slower response)
``ExtraDelay``     ``delay`` s more transport delay in the hydraulic line (whole landings)
``StuckValve``     the valve holds the last command before the onset (or ``pressure``, Pa)
``MuStep``         mu_b level times (1 + ``change``) from the onset landing
``MuRamp``         mu_b level times (1 + min(``rate`` n, ``max_change``)) n landings after onset
``MuIntermittent`` mu_b level times (1 + ``change``) on a landing with ``probability``
``AcceleratedWear`` the paper's fault (section 4.3): wear rate times ``multiplier``, mu_b level
                   falling ``mu_drop_per_landing`` per landing (at most ``mu_drop_max``);
                   bit for bit the ``"faulty"`` degradation profile
``RunwayPatches``  the runway friction changes along the runway: from ``x`` m on, the
                   Burckhardt friction of another runway (e.g. dry -> wet -> ice)
=================  ====================================================================

Sensors are ``"speed"`` (reference ground speed v_ref), ``"wheel"`` (wheel speed omega) and
``"pressure"`` (brake pressure P_b). Faults compose: a :class:`FaultSet` holds any number, by
name with :func:`parse_faults` (``"pressure_bias:bias=1e5,onset_landing=41,end_landing=50"``,
several joined by ``+``), from a list of dicts, or from a JSON profile file (``@file.json``; a
profile may name other profiles, ``"@other.json"``, but not itself, directly or not).

Every field has a documented range (:data:`SENSOR_LIMITS` for the sensor faults' magnitudes, the
classes' ``check``); a value outside it, a key given twice with two values, an unknown key or a
malformed one is a one-line ``ValueError`` naming the fault and the field, raised when the spec is
parsed. What
depends on the simulator's settings (``extra_delay``: the kernels' delay line holds at most
``kernels.N_DELAY_MAX`` physics steps of delay in all) is checked when the faults are installed
on a campaign (:meth:`FaultSet.check_params`: the env's construction and reset, a brake life),
before anything changes.

Randomness: spikes, dropouts and intermittent faults draw from a counter-based generator keyed by
the landing's first sensor-noise draw (itself from the env's ``np_random``): the same seed gives
the same faulty trajectory, and a fault never shifts the sensor-noise stream, so a faulty
landing and its healthy twin see the same noise.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from . import kernels as K

SENSORS = ("speed", "wheel", "pressure")
"""The BCU's sensors: reference ground speed (m/s), wheel speed (rad/s), brake pressure (Pa)."""
SENSOR_UNITS = {"speed": "m/s", "wheel": "rad/s", "pressure": "Pa"}
FAULT_CLASSES = ("sensor", "actuator", "brake", "runway")
NEVER = 1e300
"""Onset time of a sensor without a fault (never reached)."""
SENSOR_LIMITS = {"speed": 1.0e3, "wheel": 1.0e4, "pressure": 1.0e8}
"""Largest magnitude of a sensor's ``bias`` (SI), drift ``rate`` (SI per second) and spike
``amplitude`` (SI): ten times the sensor's full scale (m/s, rad/s, Pa). Anything a sensor can
read stays finite with them; the monitor reports a sensor fault for what it cannot explain."""
MAX_ONSET_LANDING = 10**7
"""Largest onset or end landing (a brake state counts at most this many landings)."""
MAX_INCLUDE_DEPTH = 16
"""Profile files naming profile files: at most this deep."""


def _number(name: str, v: Any, low: float = -math.inf, high: float = math.inf, closed: bool = True) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    v = float(v)
    if not (low <= v <= high if closed else low < v < high):
        raise ValueError(f"{name} must be in {'[' if closed else '('}{low}, {high}{']' if closed else ')'}, got {v}")
    return v


@dataclass(frozen=True)
class Fault:
    """Base of every fault: when it acts.

    Attributes:
        onset_landing: first landing (1-based) the fault acts on.
        end_landing: last landing it acts on (None: every landing from the onset on).
    """

    onset_landing: int = 1
    end_landing: int | None = None

    kind: ClassVar[str] = ""
    """``sensor``, ``actuator``, ``brake`` or ``runway``."""
    name: ClassVar[str] = ""

    def __post_init__(self) -> None:
        if isinstance(self.onset_landing, bool) or not isinstance(self.onset_landing, (int, np.integer)):
            raise ValueError(f"{self.label}: onset_landing must be an integer >= 1, got {self.onset_landing!r}")
        if not 1 <= self.onset_landing <= MAX_ONSET_LANDING:
            raise ValueError(
                f"{self.label}: onset_landing must be in [1, {MAX_ONSET_LANDING}], got {self.onset_landing}"
            )
        if self.end_landing is not None and (
            isinstance(self.end_landing, bool)
            or not isinstance(self.end_landing, (int, np.integer))
            or not self.onset_landing <= self.end_landing <= MAX_ONSET_LANDING
        ):
            raise ValueError(
                f"{self.label}: end_landing must be an integer in [onset_landing, {MAX_ONSET_LANDING}], "
                f"got {self.end_landing!r}"
            )
        object.__setattr__(self, "onset_landing", int(self.onset_landing))
        if self.end_landing is not None:
            object.__setattr__(self, "end_landing", int(self.end_landing))
        self.check()

    def check(self) -> None:
        """Validate the magnitude (``ValueError``)."""

    @property
    def label(self) -> str:
        return self.registry_name()

    def registry_name(self) -> str:
        """The name :func:`parse_faults` knows it by."""
        return self.name

    def active(self, landing: int) -> bool:
        """Whether it acts on the 1-based ``landing``."""
        return landing >= self.onset_landing and (self.end_landing is None or landing <= self.end_landing)

    def to_dict(self) -> dict[str, Any]:
        """``{"name": ..., **fields}``: what :func:`parse_faults` reads back."""
        d = {"name": self.registry_name()}
        d.update({k: v for k, v in asdict(self).items() if k != "sensor"})
        return d


@dataclass(frozen=True)
class _SignalFault(Fault):
    """A fault that acts from ``onset_time`` s after touchdown within its landings."""

    onset_time: float = 0.0

    def check(self) -> None:
        _number(f"{self.label}: onset_time", self.onset_time, 0.0)


@dataclass(frozen=True)
class _SensorFault(_SignalFault):
    sensor: str = "pressure"
    kind: ClassVar[str] = "sensor"

    def check(self) -> None:
        if self.sensor not in SENSORS:
            raise ValueError(f"unknown sensor {self.sensor!r}; expected one of {SENSORS}")
        super().check()

    def registry_name(self) -> str:
        return f"{self.sensor}_{self.name}"


@dataclass(frozen=True)
class SensorBias(_SensorFault):
    """A constant offset ``bias`` (SI: m/s, rad/s, Pa) on one sensor."""

    bias: float = 0.0
    name: ClassVar[str] = "bias"

    def check(self) -> None:
        super().check()
        lim = SENSOR_LIMITS[self.sensor]
        _number(f"{self.label}: bias", self.bias, -lim, lim)


@dataclass(frozen=True)
class SensorGain(_SensorFault):
    """A scale-factor error: the sensor reads ``gain`` times the true value."""

    gain: float = 1.1
    name: ClassVar[str] = "gain"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: gain", self.gain, 0.0, 10.0)


@dataclass(frozen=True)
class SensorDrift(_SensorFault):
    """An offset growing at ``rate`` (SI per second) from the onset time of each landing."""

    rate: float = 0.0
    name: ClassVar[str] = "drift"

    def check(self) -> None:
        super().check()
        lim = SENSOR_LIMITS[self.sensor]
        _number(f"{self.label}: rate", self.rate, -lim, lim)


@dataclass(frozen=True)
class SensorStuck(_SensorFault):
    """The sensor freezes: from the onset time it repeats its last healthy sample."""

    name: ClassVar[str] = "stuck"


@dataclass(frozen=True)
class SensorDropout(_SensorFault):
    """Missing samples: each sample is lost with ``probability``; the BCU repeats the last one."""

    probability: float = 0.3
    name: ClassVar[str] = "dropout"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: probability", self.probability, 0.0, 1.0)


@dataclass(frozen=True)
class SensorSpikes(_SensorFault):
    """Each sample jumps by +-``amplitude`` (SI) with ``probability`` (EMI, a loose connector)."""

    probability: float = 0.05
    amplitude: float = 0.0
    name: ClassVar[str] = "spikes"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: probability", self.probability, 0.0, 1.0)
        _number(f"{self.label}: amplitude", self.amplitude, 0.0, SENSOR_LIMITS[self.sensor])


@dataclass(frozen=True)
class SensorNoise(_SensorFault):
    """The sensor's noise standard deviation times ``factor`` (a degrading sensor or harness)."""

    factor: float = 5.0
    name: ClassVar[str] = "noise"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: factor", self.factor, 0.0, 1e4)


@dataclass(frozen=True)
class PressureLoss(_SignalFault):
    """A hydraulic leak: the pressure reaching the brake is (1 - ``loss``) times the commanded one."""

    loss: float = 0.3
    kind: ClassVar[str] = "actuator"
    name: ClassVar[str] = "pressure_loss"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: loss", self.loss, 0.0, 1.0)


@dataclass(frozen=True)
class SlowValve(_SignalFault):
    """A sluggish servo valve: its bandwidth (natural frequency) times ``factor``."""

    factor: float = 0.3
    kind: ClassVar[str] = "actuator"
    name: ClassVar[str] = "slow_valve"

    def check(self) -> None:
        super().check()
        _number(f"{self.label}: factor", self.factor, 0.0, 1.0, closed=False)


@dataclass(frozen=True)
class StuckValve(_SignalFault):
    """A stuck servo valve: from the onset time the brake gets the last command before it, or
    ``pressure`` (Pa) if given (a valve stuck at a fixed opening)."""

    pressure: float | None = None
    kind: ClassVar[str] = "actuator"
    name: ClassVar[str] = "stuck_valve"

    def check(self) -> None:
        super().check()
        if self.pressure is not None:
            _number(f"{self.label}: pressure", self.pressure, 0.0)


@dataclass(frozen=True)
class ExtraDelay(Fault):
    """``delay`` s more transport delay in the hydraulic line (whole landings from the onset)."""

    delay: float = 0.02
    kind: ClassVar[str] = "actuator"
    name: ClassVar[str] = "extra_delay"

    def check(self) -> None:
        _number(f"{self.label}: delay", self.delay, 0.0, 1.0)


@dataclass(frozen=True)
class MuStep(Fault):
    """A step in the brake friction: the mu_b level times (1 + ``change``) from the onset landing
    (glazing: < 0; contamination of the pads)."""

    change: float = -0.15
    kind: ClassVar[str] = "brake"
    name: ClassVar[str] = "mu_step"

    def check(self) -> None:
        _number(f"{self.label}: change", self.change, -0.9, 2.0)

    def mu_factor(self, landing: int, u: float) -> float:
        return 1.0 + self.change


@dataclass(frozen=True)
class MuRamp(Fault):
    """A friction drift: n landings after the onset the mu_b level is times (1 + min(rate n,
    max_change)) (rate and max_change of the same sign)."""

    rate: float = -0.01
    max_change: float = -0.3
    kind: ClassVar[str] = "brake"
    name: ClassVar[str] = "mu_ramp"

    def check(self) -> None:
        _number(f"{self.label}: rate", self.rate, -1.0, 1.0)
        _number(f"{self.label}: max_change", self.max_change, -0.9, 2.0)
        if self.rate * self.max_change < 0:
            raise ValueError(f"{self.label}: rate and max_change must have the same sign")

    def mu_factor(self, landing: int, u: float) -> float:
        n = landing - self.onset_landing + 1
        c = self.rate * n
        c = max(c, self.max_change) if self.rate < 0 else min(c, self.max_change)
        return 1.0 + c


@dataclass(frozen=True)
class MuIntermittent(Fault):
    """An intermittent brake fault: on each landing with ``probability`` the mu_b level is times
    (1 + ``change``) (a sticking piston, contamination that comes and goes)."""

    probability: float = 0.3
    change: float = -0.25
    kind: ClassVar[str] = "brake"
    name: ClassVar[str] = "mu_intermittent"

    def check(self) -> None:
        _number(f"{self.label}: probability", self.probability, 0.0, 1.0)
        _number(f"{self.label}: change", self.change, -0.9, 2.0)

    def mu_factor(self, landing: int, u: float) -> float:
        return 1.0 + self.change if u < self.probability else 1.0


@dataclass(frozen=True)
class AcceleratedWear(Fault):
    """The paper's brake fault (section 4.3): material lost ``multiplier`` times faster and the
    mu_b level falling ``mu_drop_per_landing`` per landing after the onset (at most
    ``mu_drop_max``). The defaults are the calibration's; with them it is the ``"faulty"``
    degradation profile, bit for bit. Its onset is a landing: it cannot end (wear does not heal).
    """

    multiplier: float | None = None
    mu_drop_per_landing: float | None = None
    mu_drop_max: float | None = None
    onset_landing: int | None = None  # type: ignore[assignment]
    kind: ClassVar[str] = "brake"
    name: ClassVar[str] = "accelerated_wear"

    def __post_init__(self) -> None:
        from .degradation import calibration

        f = calibration()["faulty"]
        defaults = {
            "onset_landing": int(f["onset_landing"]) + 1,
            "multiplier": float(f["wear_multiplier"]),
            "mu_drop_per_landing": float(f["mu_drop_per_landing"]),
            "mu_drop_max": float(f["mu_drop_max"]),
        }
        for k, v in defaults.items():
            if getattr(self, k) is None:
                object.__setattr__(self, k, v)
        if self.end_landing is not None:
            raise ValueError("accelerated_wear: wear does not heal; give no end_landing")
        super().__post_init__()

    def check(self) -> None:
        _number(f"{self.label}: multiplier", self.multiplier, 1.0, 100.0)
        _number(f"{self.label}: mu_drop_per_landing", self.mu_drop_per_landing, 0.0, 1.0)
        _number(f"{self.label}: mu_drop_max", self.mu_drop_max, 0.0, 1.0)

    def profile(self, name: str = "faulty"):
        """The equivalent :class:`~brake_env.wear.DegradationProfile` (onset: after landing onset-1)."""
        from .degradation import DegradationProfile

        return DegradationProfile(
            name,
            onset_landing=self.onset_landing - 1,
            wear_multiplier=self.multiplier,
            mu_drop_per_landing=self.mu_drop_per_landing,
            mu_drop_max=self.mu_drop_max,
        )


@dataclass(frozen=True)
class RunwayPatches(Fault):
    """The runway friction changes along the runway: ``patches`` is ((x_start m, runway name),
    ...) in increasing x; the default ((100, "wet_asphalt"), (250, "ice")): from 100 m on the tire
    meets wet asphalt's Burckhardt friction, from 250 m ice's (before 100 m the landing's own
    runway). At most 3 patches."""

    patches: tuple = ((100.0, "wet_asphalt"), (250.0, "ice"))
    kind: ClassVar[str] = "runway"
    name: ClassVar[str] = "runway_patches"

    def check(self) -> None:
        pts = _patches(self.patches)
        object.__setattr__(self, "patches", pts)
        if not 1 <= len(pts) <= K.RW_MAX:
            raise ValueError(f"runway_patches: patches: give 1 to {K.RW_MAX} patches, got {len(pts)}")
        xs = [x for x, _ in pts]
        if any(not math.isfinite(x) or x < 0 for x in xs) or xs != sorted(xs):
            raise ValueError(f"runway_patches: patches: the starts must be finite, >= 0 and increasing, got {xs}")
        names = _runways()
        for _, r in pts:
            if r not in names:
                raise ValueError(f"runway_patches: patches: unknown runway {r!r}; expected one of {sorted(names)}")

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d["patches"] = [list(p) for p in self.patches]
        return d


_PATCHES_FORM = "X/RUNWAY;X/RUNWAY (text) or a list of [x_m, runway] pairs"


def _patches(value: Any) -> tuple[tuple[float, str], ...]:
    """``runway_patches``' ``patches`` as ((x, runway), ...): from the text form
    ``"100/wet_asphalt;250/ice"`` or a sequence of (x, runway) pairs; ``ValueError`` naming the
    field otherwise (the values themselves are checked by :meth:`RunwayPatches.check`)."""
    bad = ValueError(f"runway_patches: patches must be {_PATCHES_FORM}, got {value!r}")
    if isinstance(value, str):
        pairs = []
        for part in value.split(";"):
            x, sep, r = part.partition("/")
            if not sep or not r.strip() or "/" in r:
                raise bad
            try:
                pairs.append((float(x), r.strip()))
            except ValueError:
                raise bad from None
        return tuple(pairs)
    if not isinstance(value, (list, tuple)):
        raise bad
    out = []
    for p in value:
        if not isinstance(p, (list, tuple)) or len(p) != 2 or not isinstance(p[1], str):
            raise bad
        x = p[0]
        if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
            raise bad
        out.append((float(x), p[1]))
    return tuple(out)


def _runways() -> dict:
    from .params import RUNWAYS

    return {r.name: r for r in RUNWAYS}


_SENSOR_CLASSES = (SensorBias, SensorGain, SensorDrift, SensorStuck, SensorDropout, SensorSpikes, SensorNoise)
_OTHER_CLASSES = (
    PressureLoss, SlowValve, StuckValve, ExtraDelay, MuStep, MuRamp, MuIntermittent, AcceleratedWear, RunwayPatches,
)  # fmt: skip
SENSOR_DEFAULTS = {
    "bias": {"speed": 2.0, "wheel": 5.0, "pressure": 1.0e5},
    "drift": {"speed": 0.1, "wheel": 0.5, "pressure": 2.0e4},
    "spikes": {"speed": 10.0, "wheel": 20.0, "pressure": 2.0e6},
}
"""Default magnitudes of the sensor faults that have units (bias SI, drift SI/s, spike size SI)."""


def _registry() -> dict[str, tuple[type, dict[str, Any]]]:
    reg: dict[str, tuple[type, dict[str, Any]]] = {}
    for cls in _SENSOR_CLASSES:
        for s in SENSORS:
            base: dict[str, Any] = {"sensor": s}
            if cls.name == "bias":
                base["bias"] = SENSOR_DEFAULTS["bias"][s]
            elif cls.name == "drift":
                base["rate"] = SENSOR_DEFAULTS["drift"][s]
            elif cls.name == "spikes":
                base["amplitude"] = SENSOR_DEFAULTS["spikes"][s]
            reg[f"{s}_{cls.name}"] = (cls, base)
    for cls in _OTHER_CLASSES:
        reg[cls.name] = (cls, {})
    return reg


FAULTS = _registry()
"""Every fault by name: (class, default arguments)."""
FAULT_NAMES = tuple(FAULTS)


def fault_class(name: str) -> str:
    """``sensor``, ``actuator``, ``brake`` or ``runway`` of a fault name."""
    return _lookup(name)[0].kind


def _lookup(name: str) -> tuple[type, dict[str, Any]]:
    if name not in FAULTS:
        raise ValueError(f"unknown fault {name!r}; expected one of {', '.join(FAULT_NAMES)}")
    return FAULTS[name]


def make_fault(name: str, **kwargs: Any) -> Fault:
    """The named fault with its defaults overridden by ``kwargs``; ``ValueError`` on a bad name,
    argument or value."""
    cls, base = _lookup(name)
    allowed = {f.name for f in fields(cls)} - {"sensor"}
    bad = set(kwargs) - allowed
    if bad:
        raise ValueError(f"fault {name!r} takes {sorted(allowed)}; got {sorted(bad)}")
    args = {**base, **kwargs}
    for k in ("onset_landing", "end_landing"):
        v = args.get(k)
        if isinstance(v, float) and v.is_integer():
            args[k] = int(v)
    return cls(**args)


def _value(text: str) -> Any:
    t = text.strip()
    if t.lower() in ("none", "null"):
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return t


def _parse_one(spec: str) -> Fault:
    name, _, rest = spec.strip().partition(":")
    name = name.strip()
    kwargs: dict[str, Any] = {}
    if rest.strip():
        for part in rest.split(","):
            key, eq, val = part.partition("=")
            if not eq or not key.strip():
                raise ValueError(f"fault {spec!r}: expected NAME:key=value,key=value, got {part!r}")
            key = key.strip()
            value = val.strip() if key == "patches" else _value(val)  # (patches: RunwayPatches reads the text)
            if key in kwargs and kwargs[key] != value:  # (the same value twice says one thing)
                raise ValueError(f"fault {name!r}: {key} is given twice ({kwargs[key]!r} and {value!r}): give it once")
            kwargs[key] = value
    return make_fault(name, **kwargs)


@dataclass(frozen=True)
class FaultSet:
    """Any number of faults acting together (see the module docstring)."""

    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "faults", tuple(self.faults))
        for f in self.faults:
            if not isinstance(f, Fault):
                raise ValueError(f"not a fault: {f!r}")
        if sum(isinstance(f, AcceleratedWear) for f in self.faults) > 1:
            raise ValueError("at most one accelerated_wear fault")
        if sum(isinstance(f, RunwayPatches) for f in self.faults) > 1:
            raise ValueError("at most one runway_patches fault")
        for s in SENSORS:  # one onset time per sensor and landing, one spike pattern per sensor
            fs = [f for f in self.faults if isinstance(f, _SensorFault) and f.sensor == s]
            if sum(isinstance(f, SensorSpikes) for f in fs) > 1:
                raise ValueError(f"at most one {s}_spikes fault (one spike pattern on the {s} sensor)")
        for a, b in ((a, b) for i, a in enumerate(self.faults) for b in self.faults[i + 1 :]):
            same = (isinstance(a, _SensorFault) and isinstance(b, _SensorFault) and a.sensor == b.sensor) or (
                isinstance(a, (PressureLoss, SlowValve, StuckValve))
                and isinstance(b, (PressureLoss, SlowValve, StuckValve))
            )
            overlap = a.onset_landing <= (b.end_landing or 10**12) and b.onset_landing <= (a.end_landing or 10**12)
            if same and overlap and a.onset_time != b.onset_time:
                raise ValueError(f"{a.label} and {b.label} act together: give them the same onset_time")

    def __bool__(self) -> bool:
        return bool(self.faults)

    @property
    def spec(self) -> str:
        """The canonical text form (what :func:`parse_faults` reads back; "" for none)."""
        return json.dumps([f.to_dict() for f in self.faults], sort_keys=True) if self.faults else ""

    def names(self) -> list[str]:
        return [f.registry_name() for f in self.faults]

    def active(self, landing: int) -> list[Fault]:
        """The faults acting on the 1-based ``landing``."""
        return [f for f in self.faults if f.active(landing)]

    def degradation(self, base):
        """The degradation profile of a campaign: ``base`` unless an accelerated_wear fault replaces it."""
        aw = [f for f in self.faults if isinstance(f, AcceleratedWear)]
        if not aw:
            return base
        if base.onset_landing is not None:
            raise ValueError(
                f"the degradation profile {base.name!r} already has a fault: "
                "use profile 'nominal' with accelerated_wear"
            )
        return aw[0].profile("accelerated_wear")

    def mu_factor(self, landing: int, key: int) -> float:
        """Factor on the mu_b level of ``landing`` from the brake-friction faults."""
        out = 1.0
        for i, f in enumerate(self.active(landing)):
            if isinstance(f, (MuStep, MuRamp, MuIntermittent)):
                u = K.fault_uniform(float(key), float(landing), 3, i % 4)
                out *= f.mu_factor(landing, u)
        return out

    def check_params(self, p: np.ndarray) -> None:
        """``ValueError`` unless the faults of every landing fit the kernels with the settings of the
        packed parameter vector ``p`` (not changed): each landing's faults act together on some
        onset landing too, so packing those landings checks them all."""
        for landing in sorted({f.onset_landing for f in self.faults}):
            self.pack(p.copy(), landing, 0)

    def pack(self, p: np.ndarray, landing: int, key: int) -> None:
        """Write the faults acting on ``landing`` into the parameter vector ``p`` (packed for a
        healthy landing: every fault slot is 0 there)."""
        act = self.active(landing)
        sensor = [f for f in act if isinstance(f, _SensorFault)]
        if sensor:
            p[K.P_SF_FLAG] = 1.0
            p[K.P_SF_KEY] = float(key)
            for j, s in enumerate(SENSORS):
                b = K.P_SF_BASE + K.SF_N * j
                p[b : b + K.SF_N] = 0.0
                p[b + K.SF_ON] = NEVER
                p[b + K.SF_GAIN] = 1.0
                p[b + K.SF_NOISE] = 1.0
                keep = 1.0
                for f in (f for f in sensor if f.sensor == s):
                    p[b + K.SF_ON] = f.onset_time
                    if isinstance(f, SensorBias):
                        p[b + K.SF_BIAS] += f.bias
                    elif isinstance(f, SensorGain):
                        p[b + K.SF_GAIN] *= f.gain
                    elif isinstance(f, SensorDrift):
                        p[b + K.SF_DRIFT] += f.rate
                    elif isinstance(f, SensorStuck):
                        p[b + K.SF_STUCK] = 1.0
                    elif isinstance(f, SensorDropout):
                        keep *= 1.0 - f.probability
                    elif isinstance(f, SensorSpikes):
                        p[b + K.SF_SPIKE_P] = f.probability
                        p[b + K.SF_SPIKE_A] = f.amplitude
                    elif isinstance(f, SensorNoise):
                        p[b + K.SF_NOISE] *= f.factor
                p[b + K.SF_DROP_P] = 1.0 - keep
        valve = [f for f in act if isinstance(f, (PressureLoss, SlowValve, StuckValve))]
        if valve:
            p[K.P_AF_FLAG] = 1.0
            p[K.P_AF_ON] = valve[0].onset_time
            p[K.P_AF_GAIN] = 1.0
            for f in valve:
                if isinstance(f, PressureLoss):
                    p[K.P_AF_GAIN] *= 1.0 - f.loss
                elif isinstance(f, SlowValve):
                    p[K.P_AF_WN] = (p[K.P_AF_WN] or p[K.P_WN]) * f.factor
                elif isinstance(f, StuckValve):
                    p[K.P_AF_STUCK] = 1.0 if f.pressure is None else 2.0
                    p[K.P_AF_STUCKP] = 0.0 if f.pressure is None else min(f.pressure, p[K.P_PMAX])
        for f in act:
            if isinstance(f, ExtraDelay):
                n = int(p[K.P_NDELAY]) + int(round(f.delay / p[K.P_DT]))
                if n > K.N_DELAY_MAX:
                    dt = float(p[K.P_DT])
                    raise ValueError(
                        f"extra_delay: delay {f.delay:g} s makes {n} physics steps of {dt:g} s of delay in all "
                        f"(landing {landing}); the kernels hold at most {K.N_DELAY_MAX}: with these settings "
                        f"delay <= {(K.N_DELAY_MAX - int(p[K.P_NDELAY])) * dt:.4g} s in all"
                    )
                p[K.P_NDELAY] = n
            elif isinstance(f, RunwayPatches):
                p[K.P_RW_N] = len(f.patches)
                for i, (x, r) in enumerate(f.patches):
                    rw = _runways()[r]
                    p[K.P_RW_BASE + 4 * i : K.P_RW_BASE + 4 * i + 4] = (x, rw.th1, rw.th2, rw.th3)


NO_FAULTS = FaultSet()


def parse_faults(spec: Any) -> FaultSet:
    """A :class:`FaultSet` from a FaultSet, a Fault, ``None``/``""`` (none), a name spec
    (``"NAME[:key=value,...][+NAME...]"``), a JSON list of ``{"name": ..., ...}`` (what
    :attr:`FaultSet.spec` writes), a list of such dicts/specs/faults, or ``"@file.json"`` (a
    profile file holding such a list, which may name other profile files but not itself).
    ``ValueError`` (one line naming the fault and the field) on anything else: an unknown fault
    or key, a key given twice, a value of the wrong type or outside its range."""
    return _parse(spec, ())


def _parse(spec: Any, files: tuple[Path, ...]) -> FaultSet:
    """:func:`parse_faults` inside the profile files ``files`` (outermost first)."""
    if spec is None or isinstance(spec, str) and not spec.strip():
        return NO_FAULTS
    if isinstance(spec, FaultSet):
        return spec
    if isinstance(spec, Fault):
        return FaultSet((spec,))
    if isinstance(spec, str):
        s = spec.strip()
        if s.startswith("@"):
            return _parse_file(s[1:], files)
        if s.startswith(("[", "{")):  # (a JSON list of faults, or one fault as a JSON object)
            return _parse(_json(s, "faults"), files)
        return FaultSet(tuple(_parse_one(part) for part in s.split("+")))
    if isinstance(spec, dict):
        spec = [spec]
    if isinstance(spec, (list, tuple)):
        out: list[Fault] = []
        for item in spec:
            if isinstance(item, Fault):
                out.append(item)
            elif isinstance(item, str):
                out.extend(_parse(item, files).faults)
            elif isinstance(item, dict) and isinstance(item.get("name"), str):
                out.append(make_fault(item["name"], **{str(k): v for k, v in item.items() if k != "name"}))
            else:
                raise ValueError(f"faults: expected a fault name, spec or {{'name': ...}} dict, got {item!r}")
        return FaultSet(tuple(out))
    raise ValueError(f"faults: expected a fault spec string, list or FaultSet, got {type(spec).__name__}")


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """A JSON object's pairs as a dict; ``ValueError`` on a key given twice (JSON keeps the last)."""
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out and out[k] != v:  # (the same value twice says one thing)
            name = dict(pairs).get("name")
            where = f"fault {name!r}" if isinstance(name, str) else "faults"
            raise ValueError(f"{where}: {k} is given twice ({out[k]!r} and {v!r}): give it once")
        out[k] = v
    return out


def _json(text: str, what: str) -> Any:
    try:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what}: not valid JSON ({exc})") from None
    except RecursionError:
        raise ValueError(f"{what}: JSON nested too deeply") from None


def _parse_file(name: str, files: tuple[Path, ...]) -> FaultSet:
    """The faults of the profile file ``name`` (relative paths: to the working folder)."""
    from .files import read_json_file

    path = Path(name.strip())
    if not name.strip():
        raise ValueError("faults: '@' must be followed by a fault profile file name")
    key = path.resolve()
    if key in files:
        chain = " -> ".join(str(f) for f in (*files, key))
        raise ValueError(f"fault profile {path} includes itself ({chain})")
    if len(files) >= MAX_INCLUDE_DEPTH:
        raise ValueError(f"fault profile {path}: profiles nested more than {MAX_INCLUDE_DEPTH} deep")
    doc = read_json_file(path, "fault profile", object_pairs_hook=_no_duplicate_keys)
    try:
        return _parse(doc, (*files, key))
    except ValueError as exc:
        msg = str(exc)
        raise ValueError(msg if msg.startswith("fault profile") else f"fault profile {path}: {msg}") from None


def fault_text(arg: str) -> str:
    """One fault as a ``NAME[:key=value,...]`` spec, for tools that take one fault per argument
    (``brake faults --fault``): ``arg`` itself, checked, or for ``@file.json`` the single fault of
    that profile file written in that form. ``ValueError`` (naming the fault and field) otherwise."""
    text = str(arg).strip()
    if not text.startswith("@"):
        if "+" in text or text.startswith("["):
            raise ValueError(f"expected one fault NAME:key=value,... or @file.json, got {text!r}")
        _parse_one(text)
        return text
    fs = _parse_file(text[1:], ())
    if len(fs.faults) != 1:
        raise ValueError(f"fault profile {text[1:]}: expected one fault, got {len(fs.faults)} ({fs.names()})")
    f = fs.faults[0]
    cls, base = _lookup(f.registry_name())
    default = cls(**base)
    parts = []
    for k, v in f.to_dict().items():
        if k == "name" or v == default.to_dict().get(k):
            continue
        if k == "patches":
            v = ";".join(f"{x:g}/{r}" for x, r in v)
        parts.append(f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}")
    return f.registry_name() + (":" + ",".join(parts) if parts else "")


__all__ = [
    "FAULTS",
    "FAULT_CLASSES",
    "FAULT_NAMES",
    "NO_FAULTS",
    "SENSORS",
    "AcceleratedWear",
    "ExtraDelay",
    "Fault",
    "FaultSet",
    "MuIntermittent",
    "MuRamp",
    "MuStep",
    "PressureLoss",
    "RunwayPatches",
    "SensorBias",
    "SensorDrift",
    "SensorDropout",
    "SensorGain",
    "SensorNoise",
    "SensorSpikes",
    "SensorStuck",
    "SlowValve",
    "StuckValve",
    "fault_class",
    "fault_text",
    "make_fault",
    "parse_faults",
]
