"""The HUMS pipeline (paper Fig. 4): one landing's sensor trace in, the landing report out.

It works on any recorded trace with the BCU's signals (columns t, v_meas,
omega_meas, p_meas in SI, and the commanded servo current for the pressure-chain checks;
a NumPy array, a CSV file or the fast path's ``LandingResult``) plus the aircraft
configuration of the landing (known to the BCU); it never needs the simulator.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from brake_env.files import atomic_open
from brake_env.numba_cache import drop_stale_cache
from brake_env.params import (
    GRAVITY,
    AircraftConfig,
    ModelParams,
    Scenario,
    SimulationParams,
    check_number,
    get_config,
)
from brake_env.wear import MAX_LANDINGS

from .detector import AnomalyDetector, DetectorParams, SequentialDetector
from .gmm import NominalWearModel
from .observer import ObserverParams, TorqueObserver
from .robust import not_finite
from .rul import archard_increment, default_gamma_f, rul_from_gamma
from .sensor_checks import SENSOR_NAMES, SensorCheck
from .trace_checks import (
    energy_problem,
    format_problem,
    period_problem,
    range_problems,
    sample_problem,
    time_problem,
)

# the column check compiles robust.not_finite into it: drop its cache when that module changes
drop_stale_cache(__file__, (str(Path(__file__).with_name("robust.py")),))

TRACE_FIELDS = ("t", "v_meas", "omega_meas", "p_meas")
"""The BCU signals of a trace (and, optionally, ``current``: the commanded servo current, A)."""
ON_INVALID = ("raise", "skip")
BCU_SAMPLE_PERIOD = SimulationParams().control_period
"""The kit's BCU samples every control period: 0.01 s (the default ``HUMSPipeline.sample_period``)."""


class MissingCurrentWarning(UserWarning):
    """A trace without the commanded current: the pressure-chain sensor checks cannot run."""


@dataclass(frozen=True)
class SensorTrace:
    """One landing's BCU signals, one sample per control instant (SI: s, m/s, rad/s, Pa)."""

    t: np.ndarray
    v_meas: np.ndarray
    omega_meas: np.ndarray
    p_meas: np.ndarray
    landing: int | None = None
    """1-based index of the landing in the brake's life, if the recorder knows it (checked for order)."""
    current: np.ndarray | None = None
    """The servo current the BCU commanded at each sample, A (optional: the pressure-chain checks
    of :mod:`monitor.sensor_checks` need it)."""

    def __post_init__(self) -> None:
        if self.landing is not None:
            check_number(self, "landing", 1, MAX_LANDINGS, integer=True)
        if self.current is not None:
            c = np.array(self.current, dtype=np.float64)  # (an own copy, as the columns below)
            if c.shape != np.shape(self.t) or c.ndim != 1 or not_finite(c):
                raise ValueError("the trace's current column must be finite and as long as its time column")
            c.setflags(write=False)
            object.__setattr__(self, "current", c)
        # (own copies: the caller's arrays stay writable, and the columns are alike for the kernels)
        arrs = [np.array(getattr(self, f), dtype=np.float64) for f in TRACE_FIELDS]
        n = arrs[0].shape[0] if arrs[0].ndim == 1 else -1
        if n < 2 or any(a.shape != (n,) for a in arrs):
            raise ValueError("a sensor trace needs 1-D columns t, v_meas, omega_meas, p_meas of equal length >= 2")
        bad = _column_problem(*arrs)
        if bad == 1:
            raise ValueError("the sensor trace contains NaN or infinite values")
        if bad == 2:
            raise ValueError("the trace's time column must be uniformly sampled and increasing")
        for f, a in zip(TRACE_FIELDS, arrs, strict=True):
            a.setflags(write=False)
            object.__setattr__(self, f, a)

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (self.t.shape[0] - 1))

    @classmethod
    def from_array(cls, arr: np.ndarray, strict: bool = False) -> SensorTrace:
        """From an (n, >= 4) array whose first columns are t, v_meas, omega_meas, p_meas and,
        if it has a fifth, the commanded current (the fast path's trace layout); ``strict``:
        ``ValueError`` without the current."""
        a = np.asarray(arr, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] < 4:
            raise ValueError(f"expected an (n, >= 4) array with columns {TRACE_FIELDS}, got shape {a.shape}")
        if strict and a.shape[1] < 5:
            raise ValueError("the array has no commanded-current column (column 4): strict input needs it")
        return cls(a[:, 0], a[:, 1], a[:, 2], a[:, 3], current=a[:, 4] if a.shape[1] > 4 else None)

    @classmethod
    def from_csv(cls, path: str | Path, strict: bool = False) -> SensorTrace:
        """From a CSV file with a header naming (at least) t, v_meas, omega_meas, p_meas (SI), and
        optionally ``current`` (the commanded servo current, A) and a ``landing`` column (the
        landing's index, the same on every row).

        Raises ``ValueError`` for a missing, empty or malformed file, and with ``strict`` for a
        file without the ``current`` column."""
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"CSV {p} is not a file")
        if p.stat().st_size == 0:
            raise ValueError(f"CSV {p} is empty")
        try:
            data = np.genfromtxt(p, delimiter=",", names=True, invalid_raise=True)
        except (ValueError, IndexError, UnicodeDecodeError) as exc:
            raise ValueError(f"CSV {p} is not a numeric table with a header: {exc}") from None
        names = data.dtype.names or ()
        missing = [f for f in TRACE_FIELDS if f not in names]
        if missing:
            raise ValueError(f"CSV {p} lacks columns {missing}")
        if strict and "current" not in names:
            raise ValueError(f"CSV {p} has no current column (the commanded servo current): strict input needs it")
        landing = None
        if "landing" in names:
            col = np.unique(np.atleast_1d(data["landing"]))
            if col.size != 1 or not np.isfinite(col[0]) or col[0] != int(col[0]):
                raise ValueError(f"CSV {p}: the landing column must hold one integer, got {col[:5]}")
            landing = int(col[0])
        current = np.atleast_1d(data["current"]) if "current" in names else None
        try:
            return cls(*(np.atleast_1d(data[f]) for f in TRACE_FIELDS), landing=landing, current=current)
        except ValueError as exc:
            raise ValueError(f"CSV {p}: {exc}") from None

    def to_csv(self, path: str | Path) -> None:
        """Write the trace as CSV (atomically), with the ``current`` column if the trace has it and a
        ``landing`` column if the index is known (what :meth:`from_csv` reads back, bit for bit)."""
        cols = [getattr(self, f) for f in TRACE_FIELDS]
        names = list(TRACE_FIELDS)
        if self.current is not None:
            cols.append(self.current)
            names.append("current")
        if self.landing is not None:
            cols.append(np.full(self.t.shape, self.landing))
            names.append("landing")
        with atomic_open(path, "w") as f:
            np.savetxt(f, np.column_stack(cols), delimiter=",", header=",".join(names), comments="")

    def fingerprint(self) -> str:
        """A 128-bit digest of the samples (32 hex digits): the same landing recorded twice has
        the same fingerprint, and two recordings that differ in any bit of any sample differ in it
        but with probability about 2^-128 (:func:`_digest`; not a cryptographic hash)."""
        fp = self.__dict__.get("_fingerprint")
        if fp is None:  # (computed once: the columns are read-only)
            h1, h2 = _digest(*(getattr(self, f) for f in TRACE_FIELDS))
            fp = f"{int(h1):016x}{int(h2):016x}"
            object.__setattr__(self, "_fingerprint", fp)
        return fp


@nb.njit(cache=True)
def _column_problem(t, v, w, p):
    """0 for plausible columns of a trace, 1 if any value is NaN or infinite, 2 if the time steps
    are not all positive and equal (to 1e-6 of their mean, or 1e-9 s)."""
    for col in (t, v, w, p):
        if not_finite(col):
            return 1
    n = t.shape[0]
    lo, hi, total = np.inf, -np.inf, 0.0
    for i in range(n - 1):
        d = t[i + 1] - t[i]
        if not d > 0.0:
            return 2
        lo, hi, total = min(lo, d), max(hi, d), total + d
    return 2 if hi - lo > 1e-6 * max(1.0, total / (n - 1)) + 1e-9 else 0


_U = np.uint64
_GOLD, _M1, _M2 = _U(0x9E3779B97F4A7C15), _U(0xBF58476D1CE4E5B9), _U(0x94D049BB133111EB)
_SEEDS = (_U(0x243F6A8885A308D3), _U(0x13198A2E03707344), _U(0xA4093822299F31D0), _U(0x082EFA98EC4E6C89))


@nb.njit(cache=True, inline="always")
def _mix(z):
    """SplitMix64's finalizer: a bijection of uint64 in which every input bit flips about half
    the output bits."""
    z = (z ^ (z >> _U(30))) * _M1
    z = (z ^ (z >> _U(27))) * _M2
    return z ^ (z >> _U(31))


@nb.njit(cache=True)
def _digest(t, v, w, p):
    """Two 64-bit hashes of the four float64 columns' bits and lengths. Each word, mixed with its
    position (:func:`_mix`, a bijection), enters each hash as h = (h ^ word) * odd: a bijection of
    h, so two recordings that differ in one word always differ in both hashes."""
    h0, h1 = _SEEDS[0], _SEEDS[1]
    pos = _SEEDS[2]
    for col in (t, v, w, p):
        bits = col.view(np.uint64)
        for i in range(bits.shape[0]):
            pos += _GOLD
            a = _mix(bits[i] ^ pos)
            h0 = (h0 ^ a) * _M1
            h1 = (h1 ^ _mix(a + _SEEDS[3])) * _M2
        pos ^= _mix(_U(bits.shape[0]))
    return _mix(h0 ^ pos), _mix(h1 + pos)


@dataclass(frozen=True)
class LandingReport:
    """The per-landing HUMS report (paper 3: RUL, energy, friction, warning).

    Attributes:
        landing: 1-based landing index of this brake.
        rul: estimated RUL in [0, 1] (Archard on measured P_b, omega).
        gamma: estimated cumulative Archard metric, Pa m.
        energy: E_b_hat of this landing, J.
        mu_b: maneuver mean of mu_b_hat of this landing.
        c_e: estimated cumulative brake energy c_e_hat, J.
        z: Z statistic of the window (NaN until the window is full).
        component: voted GMM component, 0-based (-1 until the window is full).
        flag: brake-anomaly flag: the window Z-test's or the sequential detector's (``cusum``).
        window_n: window length N.
        expected_mu_b: nominal conditional mean of mu_b at the window's c_e.
        tested: whether the pair entered the window (False when the landing braked
            above the pressure guard for less than ``min_braking_time``, e.g. the
            landing cut short by the end of life: its mean mu_b is then dominated
            by the observer's start-up transient).
        valid: False when the trace failed the plausibility checks
            (:mod:`monitor.trace_checks`, duplicates, landing order) and the pipeline
            runs with ``on_invalid="skip"``: nothing was estimated from it (``energy``
            0, ``mu_b``/``z`` NaN, no flag) and the brake's estimates are unchanged.
        invalid_reason: what was wrong with the trace ("" when valid).
        sensor_fault: the sensor validation (:mod:`monitor.sensor_checks`) found a faulty sensor
            (or pressure chain): the landing is not tested (no brake-anomaly flag can come from
            it) and the wear and energy estimates take a nominal landing's increments instead
            of the faulty measurements (see :class:`HUMSPipeline`).
        suspected: the suspected sensors, most evidence first (``speed``, ``wheel``, ``pressure``).
        sensor_reasons: the sensor statistics above their thresholds.
        rul_archard: the paper's Archard RUL (``rul`` is the health-state estimator's when the
            pipeline has one, :mod:`monitor.prognostics`: the same until the first brake flag).
        rul_low, rul_high: the 90 % interval of ``rul``.
        wear_rate: the estimated wear-rate multiplier (1: healthy).
        rul_landings, rul_landings_low, rul_landings_high: the RUL in landings, its 90 % interval.
        hypothesis: the most probable brake hypothesis (:mod:`monitor.hypotheses`: ``nominal``,
            ``wear``, ``friction_step``, ``friction_ramp``, ``friction_intermittent``; ``nominal``
            before the first brake flag, ``""`` without a health-state estimator).
        hypothesis_prob: its model probability.
        cusum: the sequential detector's CUSUM statistic after this landing, in sigma
            (:class:`~monitor.detector.SequentialDetector`; NaN: not tested, or no such detector).
        mu_x: the landing's tire-runway friction estimate: the observer's mean F_x_hat over the
            braked samples over the braked wheel's weight m_eq g. A landing whose mu_x is far from
            the healthy landings' on its runway (``HealthEstimator.runway_anomaly``, the scenario
            known) met another runway (a patch of ice): it is not tested (no brake flag from it)
            and its ``hypothesis`` is ``runway``.
        pressure_checked: the pressure-chain sensor checks ran on this landing (False: the trace had
            no commanded current, the pipeline has no sensor validator, or the landing was not
            checked at all: invalid, or a channel out of range). A +1 bar pressure offset is
            invisible without them.
    """

    landing: int
    rul: float
    gamma: float
    energy: float
    mu_b: float
    c_e: float
    z: float
    component: int
    flag: bool
    window_n: int
    expected_mu_b: float
    tested: bool = True
    valid: bool = True
    invalid_reason: str = ""
    sensor_fault: bool = False
    suspected: tuple[str, ...] = ()
    sensor_reasons: tuple[str, ...] = ()
    rul_archard: float = float("nan")
    rul_low: float = float("nan")
    rul_high: float = float("nan")
    wear_rate: float = 1.0
    rul_landings: float = float("nan")
    rul_landings_low: float = float("nan")
    rul_landings_high: float = float("nan")
    pressure_checked: bool = False
    hypothesis: str = ""
    hypothesis_prob: float = float("nan")
    mu_x: float = float("nan")
    cusum: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (the tuples as lists); the values are plain numbers and strings,
        so a shallow copy is ``dataclasses.asdict``'s result without its recursive deep copy."""
        d = {f: getattr(self, f) for f in _REPORT_FIELDS}
        d["suspected"], d["sensor_reasons"] = list(self.suspected), list(self.sensor_reasons)
        return d


_REPORT_FIELDS = tuple(f.name for f in fields(LandingReport))


def tire_friction(est, mass: float) -> float:
    """The tire-runway friction estimate of a landing: the observer's mean tire force over its
    braked samples (those of the mu_b mean) over m_eq g (NaN without a braked sample)."""
    braked = np.isfinite(est.mu_b)
    if not braked.any():
        return float("nan")
    return float(np.mean(est.force[braked]) / (mass * GRAVITY))


def _scenario_name(config) -> str | None:
    """``config/runway`` when the landing's runway is known (a scenario or its name), else None."""
    if isinstance(config, Scenario):
        return config.name
    if isinstance(config, str) and "/" in config:
        return config
    return None


class HUMSPipeline:
    """Health monitoring + estimation + anomaly detection of one brake, landing after landing.

    Args:
        detector: a fitted :class:`AnomalyDetector` (default: the shipped GMM, default params).
        observer: torque observer settings.
        model: model parameters whose configuration constants the BCU knows.
        gamma_f: end-of-life Archard threshold, Pa m (default: the calibration).
        detector_params: settings of the default detector (ignored if ``detector`` is given).
        min_braking_time: a landing enters the anomaly window only if it braked above
            the pressure guard for at least this long, s *(assumed: 2 s; the shortest
            full landings of the pool, heavy aircraft on dry asphalt, brake about 7 s)*.
        on_invalid: what :meth:`process` does with an implausible trace (wrong units,
            flipped sign, dropouts, negative energy, a landing fed twice or out of
            order): ``"raise"`` (default) a ``ValueError`` saying what is wrong, or
            ``"skip"``: return a report with ``valid=False`` and the reason, leaving the
            brake's estimates and the anomaly window untouched.
        sensor_validator: the sensor checks run on every plausible trace (default ``"default"``:
            the shipped :class:`~monitor.sensor_checks.SensorValidator`; ``None``: none, the
            paper's pipeline). A landing with a suspected sensor fault is reported with
            ``sensor_fault=True`` and the suspects, does not enter the anomaly window, and adds a
            healthy landing's mean wear and brake energy in its configuration (fitted with the
            thresholds, ``train.sensor_fit``) to the estimates: a faulty sensor neither raises a brake
            alarm nor corrupts the RUL. Every channel repeating samples at once is a corrupt
            recording: an invalid trace (``on_invalid``). The pressure-chain checks need the
            commanded current (``SensorTrace.current``): a trace without it is processed with
            ``pressure_checked=False`` in its report and a :class:`MissingCurrentWarning` (once per
            pipeline), or refused with ``strict=True``.
        sequential: the second brake-anomaly detector beside the window Z-test (default
            ``"default"``: the shipped :class:`~monitor.detector.SequentialDetector`, a CUSUM on the
            per-landing friction residual on the detector's GMM, its threshold for the detector's
            alpha; ``None``: the Z-test alone, the paper's pipeline). A brake flag is either's.
        strict: refuse (as an invalid trace, see ``on_invalid``) a trace without the commanded current.
        sample_period: the BCU's sample period, s (default: the kit's control period, 0.01 s); a
            trace whose measured period (median time step) differs from it by more than
            :data:`~monitor.trace_checks.PERIOD_JITTER` (1 %) is an invalid trace (another time base
            gives wrong energies and a wrong friction estimate). ``None``: any period. Traces of the
            kit's own simulator (``process(..., simulated=True)``) carry their simulator's period.
    """

    strict: bool = False
    _takes_replay: bool = False
    sample_period: float | None = BCU_SAMPLE_PERIOD
    sequential: SequentialDetector | None = None
    _warned_current: bool = False  # (class defaults: a pipeline pickled before these existed loads)

    def __init__(
        self,
        detector: AnomalyDetector | None = None,
        observer: ObserverParams | None = None,
        model: ModelParams | None = None,
        gamma_f: float | None = None,
        detector_params: DetectorParams | None = None,
        min_braking_time: float = 2.0,
        on_invalid: str = "raise",
        sensor_validator: Any = "default",
        prognostics: Any = "default",
        strict: bool = False,
        sample_period: float | None = BCU_SAMPLE_PERIOD,
        sequential: Any = "default",
    ):
        self.min_braking_time = check_number(self, "min_braking_time", 0, 1e4, value=min_braking_time)
        if not isinstance(strict, (bool, np.bool_)):
            raise ValueError(f"strict must be True or False, got {strict!r}")
        self.strict = bool(strict)
        self.sample_period = (
            None if sample_period is None else check_number(self, "sample_period", 1e-4, 0.1, value=sample_period)
        )
        self._warned_current = False
        if on_invalid not in ON_INVALID:
            raise ValueError(f"on_invalid must be one of {ON_INVALID}, got {on_invalid!r}")
        self.on_invalid = on_invalid
        self.model = model or ModelParams()
        self.observer = TorqueObserver(observer, self.model)
        self.detector = detector or AnomalyDetector.from_model(NominalWearModel.load(), detector_params)
        if isinstance(sequential, str) and sequential == "default":
            sequential = SequentialDetector(model=self.detector.model_).with_alpha(self.detector.params.alpha)
        if sequential is not None and not isinstance(sequential, SequentialDetector):
            raise ValueError(f"sequential must be a SequentialDetector, 'default' or None, got {sequential!r}")
        self.sequential = sequential
        self.gamma_f = default_gamma_f() if gamma_f is None else float(gamma_f)
        rul_from_gamma(0.0, self.gamma_f)  # validates gamma_f
        if isinstance(sensor_validator, str) and sensor_validator == "default":
            from .sensor_checks import SensorValidator

            sensor_validator = SensorValidator.load()
        if sensor_validator is not None and not hasattr(sensor_validator, "check"):
            raise ValueError(f"sensor_validator must be a SensorValidator, 'default' or None, got {sensor_validator!r}")
        self.sensor_validator = sensor_validator
        from .sensor_checks import SensorValidator

        # the sensor checks run the default observer on the validator's model: this pipeline's, if equal
        self._shares_observer = (
            sensor_validator is not None
            and type(sensor_validator).statistics is SensorValidator.statistics
            and self.observer.params == ObserverParams()
            and sensor_validator.model == self.model
        )
        # a simulated landing's true pressure is its actuator replay when the actuator had the replay's
        # parameters (sensor_statistics' ``simulated``): the shipped validator's check takes it
        self._takes_replay = (
            sensor_validator is not None
            and type(sensor_validator).check is SensorValidator.check
            and type(sensor_validator).statistics is SensorValidator.statistics
        )
        if isinstance(prognostics, str) and prognostics == "default":
            from .prognostics import HealthEstimator

            prognostics = HealthEstimator.load()
        if prognostics is not None and not hasattr(prognostics, "update"):
            raise ValueError(f"prognostics must be a HealthEstimator, 'default' or None, got {prognostics!r}")
        self.prognostics = prognostics
        from brake_env.tire import tire_calibration
        from brake_env.wear import calibration

        self.nominal_gamma = self.gamma_f / float(calibration()["target_nominal_life"])
        self.nominal_energy = float(tire_calibration()["brake_energy_per_landing_J"])
        self.reset()

    def reset(self, gamma: float = 0.0, c_e: float = 0.0, landings: int = 0) -> None:
        """New brake (or a used one with a known maintenance record): clear the window.

        ``gamma`` (Pa m) and ``c_e`` (J) must be finite and >= 0, ``landings`` an integer >= 0.
        """
        gamma = check_number(self, "gamma", 0, math.inf, value=gamma)
        c_e = check_number(self, "c_e", 0, math.inf, value=c_e)
        landings = check_number(self, "landings", 0, MAX_LANDINGS, integer=True, value=landings)
        self.gamma, self.c_e, self.landings = float(gamma), float(c_e), int(landings)
        self.last_report: LandingReport | None = None
        self._seen: dict[str, int] = {}
        self.detector.reset()
        if getattr(self, "sequential", None) is not None:
            self.sequential.reset()
        if getattr(self, "prognostics", None) is not None:
            self.prognostics.reset(self.gamma / self.gamma_f)

    @property
    def rul(self) -> float:
        return rul_from_gamma(self.gamma, self.gamma_f)

    def process(
        self,
        trace: SensorTrace | np.ndarray | Any,
        config: AircraftConfig | Scenario | str | int,
        landing: int | None = None,
        *,
        simulated: bool | None = None,
    ) -> LandingReport:
        """Process one landing's trace (``SensorTrace``, array with the trace layout, or a
        ``LandingResult``) flown in configuration ``config``; returns the report.

        ``landing`` (or the trace's own ``landing``) is the landing's 1-based index in the
        brake's life, if known: it must be the next one (``self.landings + 1``). The trace is
        checked first (:mod:`monitor.trace_checks`, and that it was not processed before);
        an implausible one raises ``ValueError`` or, with ``on_invalid="skip"``, gives an
        invalid report (see :class:`LandingReport`).

        ``simulated``: the trace comes from the kit's own simulated BCU (default: True for the
        fast path's ``LandingResult``, False otherwise), whose units and sample period are right
        by construction: a channel outside the unit guards is then a faulty sensor (a
        ``sensor_fault`` report naming it), not a unit error, and any other implausible trace
        gives an invalid report, never an exception (the env, the lifetime runners and the
        :class:`~monitor.wrappers.HUMSWrapper` keep going through every simulated fault). A recorded
        trace's units are judged on the bulk of its samples (:data:`~monitor.trace_checks.OUTLIER_FRACTION`):
        a few samples still out of range (a spiking pressure sensor) are a faulty sensor too, a
        ``sensor_fault`` report suspecting it, whose ``sensor_reasons`` count them.
        """
        replayed = None  # (the simulator's actuator parameters and true pressure: the replay's, see below)
        if hasattr(trace, "column") and hasattr(trace, "summary"):  # the fast path's LandingResult
            simulated = True if simulated is None else simulated
            if getattr(trace, "actuator", None) is not None and not trace.trace.flags.writeable:
                replayed = (trace.actuator, trace.column("pressure"))  # (the simulator's own, unedited)
            try:
                trace = SensorTrace(*(trace.column(c) for c in TRACE_FIELDS), current=trace.column("current"))
            except ValueError as exc:  # (non-finite samples: nothing to estimate from)
                if not simulated:
                    raise
                return self.invalid_report(f"unusable trace: {exc}")
        if not isinstance(trace, SensorTrace):
            trace = SensorTrace.from_array(trace)
        simulated = bool(simulated)
        cfg = get_config(config)
        problem, counts = self._problem(trace, landing, simulated)
        check = None
        est = None
        if problem is None:  # (a recorded trace's units passed format_problem, judged on the bulk of its samples)
            out_of_range = range_problems(trace.t, trace.v_meas, trace.omega_meas, trace.p_meas, self.model)
            if out_of_range:  # in SI, yet out of range: a faulty sensor, e.g. pressure spikes (nothing estimated)
                suspects = tuple(dict.fromkeys(sensor for sensor, _ in out_of_range))
                check = SensorCheck(True, suspects, tuple(f"{sensor}: {what}" for sensor, what in out_of_range))
                return self._sensor_fault(trace, check, cfg, pressure_checked=False)
        checked = self.sensor_validator is not None and trace.current is not None
        if problem is None and self.sensor_validator is not None and trace.current is None and not self._warned_current:
            self._warned_current = True
            warnings.warn(
                "the trace has no commanded-current column: the pressure-chain sensor checks are skipped "
                "(pressure_checked=False in every such report; HUMSPipeline(strict=True) refuses such traces)",
                MissingCurrentWarning,
                stacklevel=2,
            )
        if problem is None and self.sensor_validator is not None:
            if self._shares_observer:  # the validator's observer is this one: run it once for both
                est = self.observer.estimate(trace.v_meas, trace.omega_meas, trace.p_meas, trace.dt, cfg)
            if replayed is not None and self._takes_replay:  # (its actuator replay from the simulator's bits)
                check = self.sensor_validator.check(trace, cfg, est, replayed)
            elif est is not None:
                check = self.sensor_validator.check(trace, cfg, est)
            else:
                check = self.sensor_validator.check(trace, cfg)
            stuck_all = all(any(r.startswith(f"{s}_repeats=") for r in check.reasons) for s in SENSOR_NAMES)
            if stuck_all:  # every channel repeating samples at once: the recorder, not a sensor
                problem = f"every sensor repeats samples at once (a corrupt recording): {', '.join(check.reasons)}"
            elif check.fault:
                return self._sensor_fault(trace, check, cfg, pressure_checked=checked)
        if problem is None:
            problem = sample_problem(trace.t, trace.v_meas, trace.omega_meas, trace.p_meas, self.model)
        if problem is None:
            if est is None:
                est = self.observer.estimate(trace.v_meas, trace.omega_meas, trace.p_meas, trace.dt, cfg)
            problem = energy_problem(est.energy, float(trace.t[-1] - trace.t[0]))
            judged = est.n_guarded * trace.dt >= self.min_braking_time  # (a shorter estimate is not used)
            if problem is None and judged and np.isfinite(est.mu_b_mean) and not 0.0 < est.mu_b_mean < 2.0:
                problem = f"the estimated brake friction {est.mu_b_mean:.3g} is outside (0, 2): inconsistent channels"
        if problem is not None:
            if self.on_invalid == "raise" and not simulated:
                raise ValueError(f"landing {self.landings + 1}: {problem}")
            return self.invalid_report(problem, counts)
        dt = trace.dt
        d_gamma = float(archard_increment(trace.p_meas, trace.omega_meas, self.model.brake.effective_radius, dt))
        self.gamma += d_gamma
        self.c_e += est.energy
        self.landings += 1
        self._seen[trace.fingerprint()] = self.landings
        mu = est.mu_b_mean
        tested = bool(np.isfinite(mu) and est.n_guarded * dt >= self.min_braking_time)
        mu_x = tire_friction(est, self.observer.vehicle(cfg).mass)
        runway = _scenario_name(config)
        off_runway = bool(
            tested and runway is not None and self.prognostics is not None
            and getattr(self.prognostics, "runway_anomaly", None) is not None
            and self.prognostics.runway_anomaly(runway, mu_x)
        )  # fmt: skip
        if off_runway:  # the tire met another runway: its friction estimate is not the brake's
            tested = False
        cusum = float("nan")
        if tested:
            w = self.detector.update(self.c_e, mu)
            z, comp, flag, expected = w.z, w.component, w.flag, w.expected_mu_b
            if self.sequential is not None:  # the second detector: a flag is either's
                s = self.sequential.update(self.c_e, mu)
                flag, cusum = flag or s.flag, s.statistic
        else:  # (almost) no braking above the pressure guard: nothing to test
            z, comp, flag, expected = float("nan"), -1, False, float("nan")
        rep = LandingReport(
            self.landings,
            self.rul,
            self.gamma,
            est.energy,
            mu,
            self.c_e,
            z,
            comp,
            flag,
            int(self.detector.window_),
            expected,
            tested,
            pressure_checked=checked,
            mu_x=mu_x,
            cusum=cusum,
        )
        rep = self._with_health(rep, d_gamma, mu if tested else None)
        if off_runway:
            from dataclasses import replace

            rep = replace(rep, hypothesis="runway", hypothesis_prob=1.0)
        self.last_report = rep
        return rep

    def invalid_report(self, reason: str, flown: bool = True) -> LandingReport:
        """The report of a landing nothing could be estimated from (``valid=False``, ``reason``);
        the brake's estimates and the anomaly window are untouched, the landing counted if ``flown``."""
        self.landings += int(flown)
        nan = float("nan")
        rep = LandingReport(
            self.landings, self.rul, self.gamma, 0.0, nan, self.c_e, nan, -1, False,
            int(self.detector.window_), nan, False, False, reason,
        )  # fmt: skip
        self.last_report = rep
        return rep

    def _sensor_fault(self, trace: SensorTrace, check, cfg, pressure_checked: bool) -> LandingReport:
        """The report of a landing with a suspected sensor fault (the policy of the class docstring)."""
        gamma, energy = getattr(self.sensor_validator, "nominal_landing_", {}).get(
            cfg.name, (self.nominal_gamma, self.nominal_energy)
        )
        d_gamma = gamma * self.gamma_f / default_gamma_f()
        self.gamma += d_gamma
        self.c_e += energy
        self.landings += 1
        self._seen[trace.fingerprint()] = self.landings
        nan = float("nan")
        rep = LandingReport(
            self.landings, self.rul, self.gamma, energy, nan, self.c_e, nan, -1, False,
            int(self.detector.window_), nan, False, True, "", True, tuple(check.suspected), tuple(check.reasons),
            pressure_checked=pressure_checked,
        )  # fmt: skip
        rep = self._with_health(rep, d_gamma, None)
        self.last_report = rep
        return rep

    def _with_health(self, rep: LandingReport, d_gamma: float, mu: float | None) -> LandingReport:
        """The report with the health-state estimator's RUL (and the Archard one kept)."""
        from dataclasses import replace

        if self.prognostics is None:
            return replace(rep, rul_archard=rep.rul, rul_low=rep.rul, rul_high=rep.rul)
        h = self.prognostics.update(d_gamma / self.gamma_f, mu, rep.flag)
        if not h.filtering:  # no brake flag yet: Archard's RUL itself (not a re-summed copy)
            n = h.rul_landings
            return replace(
                rep, rul_archard=rep.rul, rul_low=rep.rul, rul_high=rep.rul, rul_landings=n, rul_landings_low=n,
                rul_landings_high=n, hypothesis=h.hypothesis, hypothesis_prob=h.hypothesis_prob,
            )  # fmt: skip
        return replace(
            rep,
            rul=h.rul,
            rul_archard=rep.rul,
            rul_low=h.rul_low,
            rul_high=h.rul_high,
            wear_rate=h.wear_rate,
            rul_landings=h.rul_landings,
            rul_landings_low=h.rul_landings_low,
            rul_landings_high=h.rul_landings_high,
            hypothesis=h.hypothesis,
            hypothesis_prob=h.hypothesis_prob,
        )

    def _problem(self, trace: SensorTrace, landing: int | None, simulated: bool) -> tuple[str | None, bool]:
        """(what is wrong with the trace or None, whether a skipped landing still counts as flown);
        ``simulated``: a trace of the kit's own BCU (its channels' ranges are judged by the caller)."""
        if landing is not None:
            landing = check_number(self, "landing", 1, MAX_LANDINGS, integer=True, value=landing)
        if trace.landing is not None and landing is not None and trace.landing != landing:
            return f"the trace says landing {trace.landing}, the caller {landing}", False
        index = landing if landing is not None else trace.landing
        previous = self._seen.get(trace.fingerprint())
        if previous is not None:
            return f"this trace was already processed as landing {previous} (duplicate)", False
        if index is not None and index != self.landings + 1:
            order = "out of order" if index <= self.landings else "landings missing"
            return f"landing {index} arrives after landing {self.landings} ({order})", False
        if self.landings >= MAX_LANDINGS:
            return f"the brake record already counts {self.landings:,} landings, the most it holds", False
        if self.strict and trace.current is None:
            return (
                "the trace has no commanded-current column (current): the pressure-chain sensor checks "
                "cannot run, and this pipeline takes strict input (strict=True)"
            ), True
        if simulated:
            return time_problem(trace.t), True
        problem = format_problem(trace.t, trace.v_meas, trace.omega_meas, trace.p_meas, self.model)
        if problem is None and self.sample_period is not None:
            problem = period_problem(trace.t, self.sample_period)
        return problem, True
