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
any recorded trace; ``brake fit sensors`` fits the shipped thresholds
(``monitor/data/sensor_checks.json``) on healthy PID lives and ``--check`` verifies them. The
pressure-chain statistics need the commanded current in the trace (``SensorTrace.current``);
without it they are not computed. A leak, a slow or stuck valve and a biased pressure sensor
all make P_meas disagree with the command: the monitor reports the pressure chain (``pressure``)
for all of them.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from brake_env import kernels as K
from brake_env.model import pack_params
from brake_env.numba_cache import drop_stale_cache
from brake_env.params import AircraftConfig, ModelParams, SimulationParams, get_config

from .observer import ObserverParams, TorqueObserver
from .robust import mean, median, median5_residual

# the statistics kernel compiles the robust module's kernels into it: drop its cache when that changes
drop_stale_cache(__file__, (str(Path(__file__).with_name("robust.py")),))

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
N_STATISTICS = len(STATISTICS)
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


@functools.lru_cache(maxsize=64)
def _packed_config(config: AircraftConfig, model: ModelParams, sim: SimulationParams) -> np.ndarray:
    """The kernel parameters of a configuration's actuator replay (cached, so read-only)."""
    from brake_env.params import RUNWAYS, Scenario

    p = pack_params(
        Scenario(0, config, RUNWAYS[0]), model, sim, mu_level=0.4, wear_multiplier=1.0, gamma0=0.0, gamma_f=1.0,
        gamma_ref=1.0,
    )  # fmt: skip
    p.setflags(write=False)
    return p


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
    simulated: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict[str, float]:
    """The statistics of the module docstring for one landing (SI columns; NaN where undefined).

    ``innovation``: the wheel innovation of the default torque observer over these signals
    (``TorqueObserver(model=model).estimate(v, w, p, dt, config).wheel_innovation``), if the caller
    already ran it (the HUMS pipeline does); else it is computed here. The arithmetic is one
    compiled kernel (:func:`_statistics`) that rounds as NumPy does (its pairwise sums and
    medians, :mod:`monitor.robust`): the values are bit for bit those of the NumPy formulation
    the shipped thresholds were fitted with (``tests/test_sensor_checks.py`` compares them).

    ``simulated``: ``(parameters, pressure)`` of a landing of the kit's simulator, its kernel
    parameters at :data:`~brake_env.kernels.REPLAY_SLOTS` and its true pressure at each sample
    (the fast path's ``LandingResult.actuator`` and ``pressure`` column). Where those parameters
    are the replay's, the true pressure is the actuator replay bit for bit and is taken as it
    (the replay is the largest compiled part of the HUMS per landing); else the replay runs.
    """
    model = model or ModelParams()
    v, w, p = (np.ascontiguousarray(x, dtype=np.float64) for x in (v, w, p))
    n = len(t)
    dt = float((t[-1] - t[0]) / max(n - 1, 1))
    cfg = get_config(config)
    p_model = _EMPTY
    if current is not None and len(current) == n and sim is None:
        sim = SimulationParams(control_period=dt) if abs(dt - _DEFAULT_SIM.control_period) > 1e-9 else None
    if current is not None and len(current) == n:
        params = _packed_config(cfg, model, sim or _DEFAULT_SIM)
        if simulated is not None and np.array_equal(simulated[0], params[K.REPLAY_SLOTS]) and len(simulated[1]) == n:
            p_model = np.ascontiguousarray(simulated[1], dtype=np.float64)  # (the replay's own bits)
        else:
            p_model = np.zeros(n)
            K.replay_pressure(params, np.asarray(current, float), p_model)
    # the wheel's own dynamics (which any controller excites) removed: the observer's innovation,
    # once the observer settled, on landings long enough to judge (else those statistics are NaN)
    k0 = int(round(_SETTLE_TIME / dt)) + 1
    innov = _EMPTY
    if n - k0 >= MIN_SETTLED:
        if innovation is None:
            innovation = TorqueObserver(model=model).estimate(v, w, p, dt, cfg).wheel_innovation
        innov = np.ascontiguousarray(innovation[k0:], dtype=np.float64)
    out = _statistics(v, w, p, p_model, p_model.size == n, innov, innov.size > 0, _constants(cfg, model, dt))
    return dict(zip(STATISTICS, out.tolist(), strict=True))


_EMPTY = np.zeros(0)
_SETTLE_TIME = ObserverParams().settle_time
"""The default torque observer's settling time, s (the wheel statistics start after it)."""


def _constants(cfg: AircraftConfig, model: ModelParams, dt: float) -> np.ndarray:
    """The scalars of :func:`_statistics`, each computed as the NumPy formulation computes it."""
    from .trace_checks import MAX_SPEED_STEP, MAX_WHEEL_ACCEL

    sens, wheel = model.sensors, model.wheel
    return np.array([
        sens.speed_noise, sens.wheel_speed_noise, sens.pressure_noise,
        MAX_SPEED_STEP + 20.0 * dt, MAX_WHEEL_ACCEL * dt + 30.0,
        wheel.radius, cfg.mass * wheel.load_share * 9.81, _lift(model), wheel.vertical_stiffness,
        sens.wheel_speed_noise * wheel.radius,
    ])  # fmt: skip


@nb.njit(cache=True)
def _count_repeats(x):
    c = 0
    for i in range(1, x.shape[0]):
        c += x[i] == x[i - 1]
    return float(c)


@nb.njit(cache=True)
def _spike_rate(x, sig):
    """Samples further than SPIKE_SIGMA noise stds from their 5-sample median, per sample
    (over at least SPIKE_SPAN samples)."""
    r = median5_residual(x)
    c = 0
    for i in range(r.shape[0]):
        c += abs(r[i]) > SPIKE_SIGMA * sig
    return c / max(x.shape[0], SPIKE_SPAN)


@nb.njit(cache=True)
def _noise(x, sig):
    """Robust std of the second difference over sqrt(6) noise stds (NaN under 3 samples)."""
    n = x.shape[0]
    if n < 3:
        return np.nan
    d2 = np.empty(n - 2)
    for i in range(n - 2):
        d2[i] = abs(x[i + 2] - 2.0 * x[i + 1] + x[i])  # white noise: std sqrt(6) sigma; a trend: 0
    return 1.4826 * median(d2) / (np.sqrt(6.0) * sig)


@nb.njit(cache=True)
def _max_step(x):
    m = 0.0
    for i in range(1, x.shape[0]):
        m = max(m, abs(x[i] - x[i - 1]))
    return m


@nb.njit(cache=True, inline="always")
def _slip_sigma(v, sig_v, sig_wr):
    """The noise std of the measured slip at speed ``v`` (``sig_wr``: the wheel speed's noise std
    times the wheel radius)."""
    vs = max(v, 1.0)
    return math.hypot(sig_v / vs, sig_wr / vs)


@nb.njit(cache=True)
def _statistics(v, w, p, p_model, has_model, innov, has_innov, c):
    """The statistics, in :data:`STATISTICS` order, of the measured columns ``v``, ``w``, ``p``
    (with the replayed pressure ``p_model`` if ``has_model``, the settled wheel innovation
    ``innov`` if ``has_innov``); ``c``: :func:`_constants`."""
    sig_v, sig_w, sig_p = c[0], c[1], c[2]
    n = v.shape[0]
    out = np.full(N_STATISTICS, np.nan)
    x = p
    if has_model:
        x = p - p_model  # the pressure's own dynamics removed
        out[0] = abs(mean(x, n)) / (sig_p / np.sqrt(n))
        out[1] = np.sqrt(mean(x * x, n)) / sig_p
    out[2], out[3], out[4] = _count_repeats(v), _spike_rate(v, sig_v), _noise(v, sig_v)
    out[5] = _count_repeats(w)
    if has_innov:  # on the innovation: spikes off its running median, its robust std
        out[6] = _spike_rate(innov, sig_w)
        out[7] = 1.4826 * median(np.abs(innov - median(innov))) / sig_w
    out[8], out[9], out[10] = _count_repeats(p), _spike_rate(x, sig_p), _noise(x, sig_p)
    # jumps beyond the physics (monitor.trace_checks' bounds), in units of those bounds
    out[11], out[12] = _max_step(v) / c[3], _max_step(w) / c[4]
    # slip: the tire rolls freely at touchdown, and a wheel that still turns at the stop rolls
    slip = np.empty(n)
    for i in range(n):
        r_est = c[5] - max(0.0, (c[6] - c[7] * (v[i] * v[i])) / c[8])
        slip[i] = 1.0 - w[i] * r_est / max(v[i], 1.0)
    guard = 4.0 * sig_p
    sel, sel2 = np.empty(n), np.empty(n)
    m = 0
    for i in range(min(TOUCHDOWN_SAMPLES, n)):  # touchdown samples before the brake acts
        if p[i] < guard and (not has_model or p_model[i] < guard):
            s = _slip_sigma(v[i], sig_v, c[9])
            sel[m], sel2[m] = slip[i], s * s
            m += 1
    if m >= 2:  # the mean slip in standard errors, signed (> 0: v_ref reads high or omega low)
        out[13] = mean(sel, m) / (np.sqrt(mean(sel2, m)) / np.sqrt(m))
    # released brake (P_meas and the model's P below 4 noise stds) for more than RELAX samples in a
    # row up to and including the sample (the tire's spin-up after a release), above 5 m/s
    run, m, neg = 0, 0, 0
    for i in range(n):
        run = run + 1 if p[i] < guard and (not has_model or p_model[i] < guard) else 0
        if run >= RELAX + 1 and v[i] > 5.0:
            sel[m] = slip[i]
            m += 1
        if v[i] > 5.0 and slip[i] < 0.0 and slip[i] < -6.0 * _slip_sigma(v[i], sig_v, c[9]):  # (never drives)
            neg += 1
    if m >= 3:  # (slip, not z: long runs)
        out[14] = mean(sel, m)
    out[15] = neg
    return out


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

    def statistics(self, trace, config, estimate=None, simulated=None) -> dict[str, float]:
        """:func:`sensor_statistics` of a trace; ``estimate``: the default torque observer's
        :class:`~monitor.observer.TorqueEstimate` of it, if already computed; ``simulated`` as
        :func:`sensor_statistics`'s."""
        return sensor_statistics(
            trace.t, trace.v_meas, trace.omega_meas, trace.p_meas, config, getattr(trace, "current", None), self.model,
            innovation=None if estimate is None else estimate.wheel_innovation, simulated=simulated,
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

    def check(self, trace, config, estimate=None, simulated=None) -> SensorCheck:
        """The verdict on one landing (a fitted or loaded validator); ``estimate`` and ``simulated``
        as :meth:`statistics`."""
        if not hasattr(self, "thresholds_"):
            raise RuntimeError("SensorValidator: fit() or load() first")
        st = (
            self.statistics(trace, config, estimate)
            if simulated is None
            else self.statistics(trace, config, estimate, simulated)
        )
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
