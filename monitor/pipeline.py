"""The HUMS pipeline (paper Fig. 4): one landing's sensor trace in, the landing report out.

It works on any recorded trace with the BCU's signals (columns t, v_meas,
omega_meas, p_meas in SI; a NumPy array, a CSV file or the fast path's
``LandingResult``) plus the aircraft configuration of the landing (known to
the BCU); it never needs the simulator.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.params import CONFIGS, AircraftConfig, ModelParams, Scenario, get_scenario

from .detector import AnomalyDetector, DetectorParams
from .gmm import NominalWearModel
from .observer import ObserverParams, TorqueObserver
from .rul import archard_increment, default_gamma_f, rul_from_gamma

TRACE_FIELDS = ("t", "v_meas", "omega_meas", "p_meas")


@dataclass(frozen=True)
class SensorTrace:
    """One landing's BCU signals, one sample per control instant (SI: s, m/s, rad/s, Pa)."""

    t: np.ndarray
    v_meas: np.ndarray
    omega_meas: np.ndarray
    p_meas: np.ndarray

    def __post_init__(self) -> None:
        arrs = [np.ascontiguousarray(getattr(self, f), dtype=np.float64) for f in TRACE_FIELDS]
        n = arrs[0].shape[0] if arrs[0].ndim == 1 else -1
        if n < 2 or any(a.shape != (n,) for a in arrs):
            raise ValueError("a sensor trace needs 1-D columns t, v_meas, omega_meas, p_meas of equal length >= 2")
        if not all(np.all(np.isfinite(a)) for a in arrs):
            raise ValueError("the sensor trace contains NaN or infinite values")
        d = np.diff(arrs[0])
        if np.any(d <= 0) or (d.max() - d.min()) > 1e-6 * max(1.0, d.mean()) + 1e-9:
            raise ValueError("the trace's time column must be uniformly sampled and increasing")
        for f, a in zip(TRACE_FIELDS, arrs, strict=True):
            a.setflags(write=False)
            object.__setattr__(self, f, a)

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (self.t.shape[0] - 1))

    @classmethod
    def from_array(cls, arr: np.ndarray) -> SensorTrace:
        """From an (n, >= 4) array whose first columns are t, v_meas, omega_meas, p_meas
        (the fast path's trace layout)."""
        a = np.asarray(arr, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] < 4:
            raise ValueError(f"expected an (n, >= 4) array with columns {TRACE_FIELDS}, got shape {a.shape}")
        return cls(a[:, 0], a[:, 1], a[:, 2], a[:, 3])

    @classmethod
    def from_csv(cls, path: str | Path) -> SensorTrace:
        """From a CSV file with a header naming (at least) t, v_meas, omega_meas, p_meas."""
        data = np.genfromtxt(path, delimiter=",", names=True)
        missing = [f for f in TRACE_FIELDS if f not in (data.dtype.names or ())]
        if missing:
            raise ValueError(f"CSV {path} lacks columns {missing}")
        return cls(*(np.atleast_1d(data[f]) for f in TRACE_FIELDS))

    def to_csv(self, path: str | Path) -> None:
        np.savetxt(
            path,
            np.column_stack([getattr(self, f) for f in TRACE_FIELDS]),
            delimiter=",",
            header=",".join(TRACE_FIELDS),
            comments="",
        )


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
        flag: anomaly flag.
        window_n: window length N.
        expected_mu_b: nominal conditional mean of mu_b at the window's c_e.
        tested: whether the pair entered the window (False when the landing braked
            above the pressure guard for less than ``min_braking_time``, e.g. the
            landing cut short by the end of life: its mean mu_b is then dominated
            by the observer's start-up transient).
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

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _config(key: AircraftConfig | Scenario | str | int) -> AircraftConfig:
    if isinstance(key, AircraftConfig):
        return key
    if isinstance(key, str) and "/" not in key:
        for c in CONFIGS:
            if c.name == key:
                return c
        raise ValueError(f"unknown configuration {key!r}; expected one of {[c.name for c in CONFIGS]}")
    return get_scenario(key).config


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
    """

    def __init__(
        self,
        detector: AnomalyDetector | None = None,
        observer: ObserverParams | None = None,
        model: ModelParams | None = None,
        gamma_f: float | None = None,
        detector_params: DetectorParams | None = None,
        min_braking_time: float = 2.0,
    ):
        if not (np.isfinite(min_braking_time) and min_braking_time >= 0):
            raise ValueError(f"min_braking_time must be finite and >= 0 s, got {min_braking_time!r}")
        self.min_braking_time = float(min_braking_time)
        self.model = model or ModelParams()
        self.observer = TorqueObserver(observer, self.model)
        self.detector = detector or AnomalyDetector.from_model(NominalWearModel.load(), detector_params)
        self.gamma_f = default_gamma_f() if gamma_f is None else float(gamma_f)
        rul_from_gamma(0.0, self.gamma_f)  # validates gamma_f
        self.reset()

    def reset(self, gamma: float = 0.0, c_e: float = 0.0, landings: int = 0) -> None:
        """New brake (or a used one with a known maintenance record): clear the window."""
        self.gamma = float(gamma)
        self.c_e = float(c_e)
        self.landings = int(landings)
        self.last_report: LandingReport | None = None
        self.detector.reset()

    @property
    def rul(self) -> float:
        return rul_from_gamma(self.gamma, self.gamma_f)

    def process(
        self, trace: SensorTrace | np.ndarray | Any, config: AircraftConfig | Scenario | str | int
    ) -> LandingReport:
        """Process one landing's trace (``SensorTrace``, array with the trace layout, or a
        ``LandingResult``) flown in configuration ``config``; returns the report."""
        if hasattr(trace, "trace") and hasattr(trace, "summary"):
            trace = trace.trace
        if not isinstance(trace, SensorTrace):
            trace = SensorTrace.from_array(trace)
        cfg = _config(config)
        dt = trace.dt
        est = self.observer.estimate(trace.v_meas, trace.omega_meas, trace.p_meas, dt, cfg)
        self.gamma += float(archard_increment(trace.p_meas, trace.omega_meas, self.model.brake.effective_radius, dt))
        self.c_e += est.energy
        self.landings += 1
        mu = est.mu_b_mean
        tested = bool(np.isfinite(mu) and est.n_guarded * dt >= self.min_braking_time)
        if tested:
            w = self.detector.update(self.c_e, mu)
            z, comp, flag, expected = w.z, w.component, w.flag, w.expected_mu_b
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
        )
        self.last_report = rep
        return rep
