"""Sensor validation: does a landing's trace come from healthy sensors?

A faulty sensor looks like a faulty brake to the anomaly detector (a +1 bar pressure bias shifts
mu_b_hat = T_b_hat / (K_b P_meas) as a worn pad would), so every landing is checked first. The
checks use only what the brake control unit has (the measured signals, its own servo current,
the nominal actuator and sensor models) and give per-landing statistics:

=====================  ==========================================================  =========
statistic              what it measures                                            suspects
=====================  ==========================================================  =========
``pressure_z``         mean of P_meas - P_model (the healthy actuator replayed on  pressure
                       the commanded current) in standard errors of the mean
``pressure_rms``       RMS of P_meas - P_model over the pressure noise std          pressure
``{s}_repeats``        samples equal to the one before (a healthy noisy sensor     s
                       never repeats a float64): stuck sensors, dropouts
``{s}_spikes``         the rate of samples (over at least ``SPIKE_SPAN``) further  s
                       than ``SPIKE_SIGMA`` noise stds from their 5-sample median
``{s}_noise``          robust std of the second difference over sqrt(6) noise      s
                       stds (1 for white noise; a linear trend cancels)
=====================  ==========================================================  =========

The pressure's statistics are taken on P_meas - P_model (its own dynamics removed), the wheel
speed's on the torque observer's innovation omega_meas - omega_predicted once the observer has
settled (any controller excites the wheel far beyond its sensor noise; the innovation removes
what the model explains), on landings with at least ``MIN_SETTLED`` settled samples.

=====================  ==========================================================  =========
statistic              what it measures                                            suspects
=====================  ==========================================================  =========
``slip_touchdown``     mean measured slip over the free-rolling samples at         speed,
                       touchdown, in standard errors (the tire rolls freely: 0)    wheel
``slip_released``      mean measured slip over the samples with the brake          speed,
                       released (after the tire's spin-up), above 5 m/s            wheel
``slip_negative``      samples where the wheel turns faster than the ground by     wheel,
                       more than 6 noise stds (a braked wheel never drives)       speed
``{s}_jump``           the largest sample-to-sample jump of v_ref or omega over     s
                       what the physics allows (:mod:`monitor.trace_checks`)
=====================  ==========================================================  =========

A statistic above its threshold flags its suspects. :class:`SensorValidator` learns the thresholds
with ``fit`` on healthy landings (scikit-learn style: each threshold is ``margin`` times the
largest value the healthy landings reach, and at least the statistic's floor) and then checks
any recorded trace; ``python -m train.sensor_fit`` fits the shipped thresholds
(``monitor/data/sensor_checks.json``) on healthy PID lives and ``--check`` verifies them. The
pressure-chain statistics need the commanded current in the trace (``SensorTrace.current``);
without it they are not computed. A leak, a slow or stuck valve and a biased pressure sensor
all make P_meas disagree with the command: the monitor reports the pressure chain (``pressure``)
for all of them.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import kernels as K
from brake_env.model import pack_params
from brake_env.params import AircraftConfig, ModelParams, SimulationParams, get_config

from .robust import median, median5_residual

_DEFAULT_SIM = SimulationParams()
SENSOR_NAMES = ("speed", "wheel", "pressure")
STATISTICS = (
    "pressure_z",
    "pressure_rms",
    *(f"{s}_{k}" for s in SENSOR_NAMES for k in ("repeats", "spikes", "noise")),
    "speed_jump",
    "wheel_jump",
    "slip_touchdown",
    "slip_released",
    "slip_negative",
)
SUSPECTS = {
    "pressure_z": ("pressure",),
    "pressure_rms": ("pressure",),
    "slip_touchdown": ("speed", "wheel"),
    "slip_released": ("speed", "wheel"),
    "slip_negative": ("wheel", "speed"),
    **{f"{s}_{k}": (s,) for s in SENSOR_NAMES for k in ("repeats", "spikes", "noise", "jump")},
}
FLOORS = {
    "pressure_z": 8.0,
    "pressure_rms": 1.5,
    "slip_touchdown": 8.0,
    "slip_released": 0.02,
    "slip_negative": 1.0,
    **{f"{s}_repeats": 1.0 for s in SENSOR_NAMES},
    **{f"{s}_spikes": 0.002 for s in SENSOR_NAMES},
    **{f"{s}_noise": 1.5 for s in SENSOR_NAMES},
    "speed_jump": 1.0,
    "wheel_jump": 1.0,
}
"""Smallest threshold of each statistic (what a healthy landing can never plausibly reach)."""
SPIKE_SIGMA = 8.0
"""A sample further than this many noise stds from its neighbours' median is a spike."""
SPIKE_SPAN = 500
"""Spike rates are counted over at least this many samples (a short landing's one spike is no rate)."""
TOUCHDOWN_SAMPLES = 4
"""Samples at touchdown before the brake pressure can rise (transport delay and lag)."""
RELAX = 5
"""Samples after a brake release before the tire rolls freely again."""
MIN_SETTLED = 50
"""Samples after the observer settled needed to judge the wheel-speed sensor's noise and spikes."""
SIGNED = ("slip_touchdown", "slip_released")
"""Statistics with a sign: > 0 suspects v_ref first (it reads high), < 0 the wheel speed."""


def _median5_residual(x: np.ndarray) -> np.ndarray:
    """x minus the median of its 5-sample neighbourhood (the 2 samples at each end: 0)."""
    return median5_residual(np.ascontiguousarray(x, dtype=np.float64))


def _config_params(config: AircraftConfig, model: ModelParams, sim: SimulationParams) -> np.ndarray:
    """The kernel parameters of a configuration's actuator replay (a fresh copy of the cached vector)."""
    return _packed_config(config, model, sim).copy()


@functools.lru_cache(maxsize=64)
def _packed_config(config: AircraftConfig, model: ModelParams, sim: SimulationParams) -> np.ndarray:
    from brake_env.params import RUNWAYS, Scenario

    return pack_params(
        Scenario(0, config, RUNWAYS[0]), model, sim, mu_level=0.4, wear_multiplier=1.0, gamma0=0.0, gamma_f=1.0,
        gamma_ref=1.0,
    )  # fmt: skip


def sensor_statistics(
    t: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
    p: np.ndarray,
    config: AircraftConfig | str,
    current: np.ndarray | None = None,
    model: ModelParams | None = None,
    sim: SimulationParams | None = None,
    innovation: np.ndarray | None = None,
) -> dict[str, float]:
    """The statistics of the module docstring for one landing (SI columns; NaN where undefined).

    ``innovation``: the wheel innovation of the default torque observer over these signals
    (``TorqueObserver(model=model).estimate(v, w, p, dt, config).wheel_innovation``), if the caller
    already ran it (the HUMS pipeline does); else it is computed here.
    """
    model = model or ModelParams()
    sens = model.sensors
    sig = {"speed": sens.speed_noise, "wheel": sens.wheel_speed_noise, "pressure": sens.pressure_noise}
    cols = {"speed": np.asarray(v, float), "wheel": np.asarray(w, float), "pressure": np.asarray(p, float)}
    n = len(t)
    dt = float((t[-1] - t[0]) / max(n - 1, 1))
    out: dict[str, float] = dict.fromkeys(STATISTICS, float("nan"))
    p_model = None
    cfg = get_config(config)
    if current is not None and len(current) == n and sim is None:
        sim = SimulationParams(control_period=dt) if abs(dt - _DEFAULT_SIM.control_period) > 1e-9 else None
    if current is not None and len(current) == n:
        par = _config_params(cfg, model, sim or _DEFAULT_SIM)
        p_model = np.zeros(n)
        K.replay_pressure(par, np.asarray(current, float), p_model)
        res = cols["pressure"] - p_model
        out["pressure_z"] = float(abs(res.mean()) / (sig["pressure"] / np.sqrt(n)))
        out["pressure_rms"] = float(np.sqrt(np.mean(res**2)) / sig["pressure"])
    # the wheel's own dynamics (which any controller excites) removed: the observer's innovation,
    # once the observer settled, on landings long enough to judge (else those statistics are NaN)
    from .observer import TorqueObserver

    obs = TorqueObserver(model=model)
    k0 = int(round(obs.params.settle_time / dt)) + 1
    innov = None
    if n - k0 >= MIN_SETTLED:
        if innovation is None:
            innovation = obs.estimate(cols["speed"], cols["wheel"], cols["pressure"], dt, cfg).wheel_innovation
        innov = np.ascontiguousarray(innovation[k0:], dtype=np.float64)
    for s, x in cols.items():
        out[f"{s}_repeats"] = float(np.sum(x[1:] == x[:-1]))
        if s == "pressure" and p_model is not None:  # the pressure's own dynamics removed: P - P_model
            x = x - p_model
        if s == "wheel":  # on the innovation: spikes off its running median, its robust std
            if innov is None:
                continue
            hits = np.sum(np.abs(_median5_residual(innov)) > SPIKE_SIGMA * sig[s])
            out["wheel_spikes"] = float(hits / max(innov.size, SPIKE_SPAN))
            out["wheel_noise"] = float(1.4826 * median(np.abs(innov - median(innov))) / sig[s])
            continue
        r = _median5_residual(x)
        out[f"{s}_spikes"] = float(np.sum(np.abs(r) > SPIKE_SIGMA * sig[s]) / max(n, SPIKE_SPAN))
        d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]  # white noise: std sqrt(6) sigma; a linear trend: 0
        out[f"{s}_noise"] = float(1.4826 * median(np.abs(d2)) / (np.sqrt(6.0) * sig[s])) if d2.size else float("nan")
    # jumps beyond the physics (monitor.trace_checks' bounds), in units of those bounds
    from .trace_checks import MAX_SPEED_STEP, MAX_WHEEL_ACCEL

    out["speed_jump"] = float(np.abs(np.diff(cols["speed"])).max() / (MAX_SPEED_STEP + 20.0 * dt))
    out["wheel_jump"] = float(np.abs(np.diff(cols["wheel"])).max() / (MAX_WHEEL_ACCEL * dt + 30.0))
    # slip: the tire rolls freely at touchdown, and a wheel that still turns at the stop rolls
    r_est = model.wheel.radius - np.maximum(
        0.0,
        (cfg.mass * model.wheel.load_share * 9.81 - _lift(model) * cols["speed"] ** 2) / model.wheel.vertical_stiffness,
    )
    slip = 1.0 - cols["wheel"] * r_est / np.maximum(cols["speed"], 1.0)
    vs = np.maximum(cols["speed"], 1.0)
    sig_slip = np.hypot(sig["speed"] / vs, sig["wheel"] * model.wheel.radius / vs)  # per sample
    guard = 4.0 * sig["pressure"]
    free = cols["pressure"][:TOUCHDOWN_SAMPLES] < guard  # touchdown samples before the brake acts
    if p_model is not None:
        free &= p_model[:TOUCHDOWN_SAMPLES] < guard
    if free.sum() >= 2:
        out["slip_touchdown"] = _signed_z(slip[:TOUCHDOWN_SAMPLES][free], sig_slip[:TOUCHDOWN_SAMPLES][free])
    # released brake (P_meas and the model's P below 4 noise stds) for more than RELAX samples
    # (the tire's spin-up after a release), above 5 m/s: the tire rolls freely there too
    off = cols["pressure"] < guard
    if p_model is not None:
        off &= p_model < guard
    # more than RELAX released samples in a row up to and including sample i
    run = np.convolve(off.astype(float), np.ones(RELAX + 1))[:n] >= RELAX + 1 - 1e-9
    m = run & (cols["speed"] > 5.0)
    out["slip_released"] = float(np.mean(slip[m])) if m.sum() >= 3 else float("nan")  # (slip, not z: long runs)
    fast = cols["speed"] > 5.0
    out["slip_negative"] = float(np.sum(slip[fast] < -6.0 * sig_slip[fast]))  # a braked wheel never drives
    return out


def _signed_z(slip: np.ndarray, sig: np.ndarray) -> float:
    """Mean slip in standard errors, signed (> 0: v_ref reads high or omega low)."""
    if slip.size == 0:
        return float("nan")
    return float(np.mean(slip) / (np.sqrt(np.mean(sig**2)) / np.sqrt(slip.size)))


def _lift(model: ModelParams) -> float:
    a = model.aero
    return model.wheel.load_share * 0.5 * a.air_density * a.reference_area * a.lift_coefficient


@dataclass(frozen=True)
class SensorCheck:
    """The verdict on one landing's sensors.

    Attributes:
        fault: a sensor (or the pressure chain) is implausible.
        suspected: the suspected sensors (``speed``, ``wheel``, ``pressure``), most evidence first.
        reasons: the statistics above their thresholds, as ``"name=value>threshold"``.
        statistics: every statistic of the landing.
    """

    fault: bool
    suspected: tuple[str, ...] = ()
    reasons: tuple[str, ...] = ()
    statistics: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"sensor_fault": self.fault, "suspected": list(self.suspected), "reasons": list(self.reasons)}


class SensorValidator:
    """Plausibility and consistency checks of a landing's sensors (see the module docstring).

    Args:
        thresholds: a threshold per statistic (default: the shipped ``sensor_checks.json``; call
            :meth:`fit` to learn them from healthy landings instead).
        margin: :meth:`fit`'s factor over the largest healthy value.
        model: the nominal model the BCU knows (actuator, sensors, wheel).
    """

    def __init__(
        self, thresholds: dict[str, float] | None = None, margin: float = 1.5, model: ModelParams | None = None
    ):
        if not (isinstance(margin, (int, float)) and 1.0 <= margin <= 100.0):
            raise ValueError(f"margin must be in [1, 100], got {margin!r}")
        self.margin = float(margin)
        self.model = model or ModelParams()
        if thresholds is not None:
            self.thresholds_ = _checked(thresholds)

    @classmethod
    def load(cls, path: str | Path | None = None) -> SensorValidator:
        """The validator with the thresholds of ``path`` (default: the shipped file)."""
        if path is None:
            text = resources.files("monitor").joinpath("data/sensor_checks.json").read_text()
            doc = json.loads(text)
        else:
            from brake_env.files import read_json_file

            doc = read_json_file(path, "sensor-check thresholds")
        if not isinstance(doc, dict) or not isinstance(doc.get("thresholds"), dict):
            raise ValueError("sensor-check thresholds: expected {'thresholds': {name: value}}")
        v = cls(doc["thresholds"])
        nominal = doc.get("nominal_landing") or {}
        if not isinstance(nominal, dict) or not all(
            isinstance(x, dict) and {"gamma", "energy"} <= set(x) for x in nominal.values()
        ):
            raise ValueError("sensor-check file: nominal_landing must map configurations to {gamma, energy}")
        v.nominal_landing_ = {c: (float(x["gamma"]), float(x["energy"])) for c, x in nominal.items()}
        return v

    def statistics(self, trace, config, estimate=None) -> dict[str, float]:
        """:func:`sensor_statistics` of a trace; ``estimate``: the default torque observer's
        :class:`~monitor.observer.TorqueEstimate` of it, if already computed."""
        return sensor_statistics(
            trace.t, trace.v_meas, trace.omega_meas, trace.p_meas, config, getattr(trace, "current", None), self.model,
            innovation=None if estimate is None else estimate.wheel_innovation,
        )  # fmt: skip

    def fit(self, traces, configs) -> SensorValidator:
        """Learn the thresholds from healthy landings (``SensorTrace``s and their configurations)."""
        stats = [self.statistics(tr, c) for tr, c in zip(traces, configs, strict=True)]
        if not stats:
            raise ValueError("fit needs at least one healthy landing")
        th = {}
        for name in STATISTICS:
            vals = np.abs(np.array([s[name] for s in stats], float))
            vals = vals[np.isfinite(vals)]
            top = float(vals.max()) if vals.size else 0.0
            th[name] = max(FLOORS[name], self.margin * top)
        self.thresholds_ = th
        self.n_fitted_ = len(stats)
        return self

    def check(self, trace, config, estimate=None) -> SensorCheck:
        """The verdict on one landing (a fitted or loaded validator); ``estimate`` as :meth:`statistics`."""
        if not hasattr(self, "thresholds_"):
            raise RuntimeError("SensorValidator: fit() or load() first")
        st = self.statistics(trace, config, estimate)
        reasons, votes = [], {}
        for name in STATISTICS:
            x = st[name]
            if np.isfinite(x) and abs(x) > self.thresholds_[name]:
                reasons.append(f"{name}={x:.3g}>{self.thresholds_[name]:.3g}")
                sus = SUSPECTS[name] if not (name in SIGNED and x < 0) else SUSPECTS[name][::-1]
                # a sensor's own statistics name it; the slip consistency checks only say "v_ref or omega"
                # (a faulty sensor upsets the closed loop and the other's slip): they rank after them
                weight = 1.0 if len(SUSPECTS[name]) == 1 else 1e-6
                for rank, s in enumerate(sus):  # the first suspect of a statistic gets its evidence
                    votes[s] = max(votes.get(s, 0.0), weight * abs(x) / self.thresholds_[name] / (1 + rank))
        suspected = tuple(sorted(votes, key=lambda s: -votes[s]))
        return SensorCheck(bool(reasons), suspected, tuple(reasons), st)

    def to_dict(self) -> dict[str, Any]:
        return {
            "thresholds": dict(self.thresholds_),
            "margin": self.margin,
            "n_fitted": getattr(self, "n_fitted_", None),
        }


def _checked(th: dict) -> dict[str, float]:
    missing = set(STATISTICS) - set(th)
    extra = set(th) - set(STATISTICS)
    if missing or extra:
        raise ValueError(f"sensor-check thresholds: missing {sorted(missing)}, unexpected {sorted(extra)}")
    out = {}
    for k, v in th.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0:
            raise ValueError(f"sensor-check threshold {k} must be a positive number, got {v!r}")
        out[k] = float(v)
    return out
