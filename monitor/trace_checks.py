"""Plausibility checks of a recorded landing trace before the HUMS estimates anything from it.

A trace in the wrong units or with a broken channel does not fail loudly by
itself: pressure in bar gives a NaN friction and no test, a flipped pressure
sign makes the wear decrease, time in milliseconds ends the brake's life in one
landing. :func:`trace_problem` returns what is wrong with a trace, or ``None``;
:class:`monitor.HUMSPipeline` raises it as a ``ValueError`` or, with
``on_invalid="skip"``, marks the landing invalid in its report.

The bounds are wide physical limits of the BCU's signals (SI: s, m/s, rad/s,
Pa), not tuned to the simulator: a trace of a real aircraft of the paper's
class passes them with a large margin.

The pressure's units are judged on the bulk of the signal, not on its extremes
(:data:`OUTLIER_FRACTION`): a trace in bar, psi or MPa is wrong in every sample,
while a pressure sensor that spikes (a few samples to 500 bar, or negative) is a
faulty sensor, not a unit error: :func:`range_problems` reports its samples
beyond the physical range as a ``pressure`` finding, which
:class:`monitor.HUMSPipeline` reports as a pressure-sensor fault.
"""

from __future__ import annotations

import numpy as np

from brake_env.params import ModelParams

DT_RANGE = (1e-4, 0.1)
"""Plausible BCU sample interval, s (10 kHz to 10 Hz)."""

SPEED_RANGE = (-3.0, 150.0)
"""Plausible measured ground speed, m/s (noise allows a little below 0)."""

WHEEL_SPEED_MIN = -30.0
"""Lowest plausible measured wheel speed, rad/s (sensor noise)."""

MAX_SPEED_STEP = 3.0
"""Largest plausible change of v_meas between two samples beyond what 2 g of deceleration gives, m/s."""

MAX_WHEEL_ACCEL = 2.0e4
"""Largest plausible wheel deceleration, rad/s^2 (a wheel locking under full torque: about 6e3)."""

PRESSURE_UNIT_FLOOR = 2.0e4
"""A trace whose |P_meas| stays below this (0.2 bar) in the bulk of its samples (:data:`OUTLIER_FRACTION`),
and is not 0 there, is in another unit (bar, psi, MPa): the pressure sensor's noise alone exceeds it in
pascals. (:func:`range_problems`: a trace of the kit's BCU whose largest |P_meas| is below it.)"""

OUTLIER_FRACTION = 0.05
"""The pressure's unit checks judge the bulk of the signal: its 5th and 95th percentiles (and the 95th
of |P_meas|), the levels that all but this fraction of the samples stay within, against the physical
bounds. A unit error (bar, psi, MPa, a flipped sign) scales every sample, and a landing brakes over most
of them, so it moves these percentiles; spikes in up to 5 % of the samples (a faulty pressure sensor,
its samples reported by :func:`range_problems`) do not. (Percentiles rather than the median of the
braked samples: they need no braking threshold, which would depend on the very units being checked.)"""

PERIOD_JITTER = 0.01
"""Largest relative difference between a trace's measured sample period (the median of its time
steps) and the BCU's configured one: a BCU clock is good to parts per million, so 1 % is no jitter
but another time base (a trace resampled, stretched, or logged at another rate)."""

ENERGY_SLACK_PER_S = 500.0
"""Tolerated negative E_b_hat per second of landing, W (observer noise with the brake released)."""


def trace_problem(t: np.ndarray, v: np.ndarray, w: np.ndarray, p: np.ndarray, model: ModelParams) -> str | None:
    """What makes the trace (columns t, v_meas, omega_meas, p_meas) implausible, or ``None``:
    :func:`format_problem` or :func:`sample_problem`."""
    return format_problem(t, v, w, p, model) or sample_problem(t, v, w, p, model)


def time_problem(t: np.ndarray) -> str | None:
    """A time column not in seconds (its sample interval outside :data:`DT_RANGE`), or ``None``."""
    dt = float((t[-1] - t[0]) / (t.shape[0] - 1))
    if not DT_RANGE[0] <= dt <= DT_RANGE[1]:
        return (
            f"sample interval {dt:g} s is outside {DT_RANGE[0]:g}-{DT_RANGE[1]:g} s: the time column must be in seconds"
        )
    return None


def format_problem(t: np.ndarray, v: np.ndarray, w: np.ndarray, p: np.ndarray, model: ModelParams) -> str | None:
    """A trace in the wrong units or sign (no sensor fault looks like that), or ``None``."""
    problem = time_problem(t)
    if problem is not None:
        return problem
    vmax = float(v.max())
    if vmax > SPEED_RANGE[1]:
        return f"v_meas reaches {vmax:.3g}, above {SPEED_RANGE[1]:g} m/s: the ground speed must be in m/s"
    r = model.wheel.radius
    w_max = 1.5 * max(vmax, 1.0) / (0.7 * r) + 30.0
    if float(w.max()) > w_max:
        return (
            f"omega_meas reaches {w.max():.3g}, implausible for a {r} m wheel at up to "
            f"{vmax:.3g} m/s: the wheel speed must be in rad/s"
        )
    p_max = model.actuator.max_pressure
    low, high, level = pressure_bulk(p)  # (the bulk of the samples: a few spikes are a sensor fault)
    pct = f"{100 * (1 - OUTLIER_FRACTION):g}th percentile"
    if 0.0 < level < PRESSURE_UNIT_FLOOR and float(np.ptp(p)) > 0.0:  # (a constant channel: a stuck sensor)
        return (
            f"the {pct} of |p_meas| is {level:.3g}: the brake pressure must be in Pa (bar, psi or MPa given?); "
            "the pressure sensor's noise alone is larger in pascals"
        )
    if high > 2.0 * p_max:
        return (
            f"the {pct} of p_meas is {high:.3g} Pa, above twice P_max (P_max = {p_max:.3g} Pa) in the bulk of the "
            "signal, not in a few spikes: the pressure must be in Pa"
        )
    if low < -0.1 * p_max:
        return (
            f"the {100 * OUTLIER_FRACTION:g}th percentile of p_meas is {low:.3g} Pa: the pressure is negative in the "
            "bulk of the signal (sign flipped?)"
        )
    return None


def period_problem(t: np.ndarray, period: float, jitter: float = PERIOD_JITTER) -> str | None:
    """Whether the trace's sample period (the median time step) differs from the BCU's ``period``
    (s) by more than the relative ``jitter``, or ``None``."""
    measured = float(np.median(np.diff(t)))
    if abs(measured - period) > jitter * period:
        return (
            f"the trace's sample period is {measured:.6g} s (median time step), the BCU's is {period:g} s "
            f"(off by {100 * abs(measured / period - 1):.3g} %, more than the {100 * jitter:g} % jitter tolerated): "
            "another time base (set HUMSPipeline(sample_period=...) if the BCU samples at that rate)"
        )
    return None


def pressure_bulk(p: np.ndarray) -> tuple[float, float, float]:
    """The levels the bulk of the pressure samples stay within (:data:`OUTLIER_FRACTION`): the 5th and
    95th percentiles of ``p`` and the 95th percentile of ``|p|``."""
    low, high = np.quantile(p, [OUTLIER_FRACTION, 1.0 - OUTLIER_FRACTION])
    return float(low), float(high), float(np.quantile(np.abs(p), 1.0 - OUTLIER_FRACTION))


def pressure_outliers(p: np.ndarray, model: ModelParams) -> list[str]:
    """The pressure samples beyond the physical range (above twice P_max, below -0.1 P_max), counted:
    what :func:`range_problems` reports of them (empty: none)."""
    p_max = model.actuator.max_pressure
    out = []
    high, low = int(np.count_nonzero(p > 2.0 * p_max)), int(np.count_nonzero(p < -0.1 * p_max))
    if high:
        out.append(
            f"p_meas reaches {p.max():.3g} Pa, above twice P_max (P_max = {p_max:.3g} Pa), in {_share(high, p.size)}"
        )
    if low:
        out.append(
            f"p_meas falls to {p.min():.3g} Pa, below -0.1 P_max (P_max = {p_max:.3g} Pa), in {_share(low, p.size)}"
        )
    return out


def _share(n: int, size: int) -> str:
    return f"{n} of {size} samples ({100 * n / size:.2g} %)"


def range_problems(
    t: np.ndarray, v: np.ndarray, w: np.ndarray, p: np.ndarray, model: ModelParams
) -> list[tuple[str, str]]:
    """The channels of a trace that read outside any plausible range, as (sensor, what) pairs (sensor
    ``speed``, ``wheel`` or ``pressure``): such a reading is a faulty sensor, not a unit error, in a
    trace from the kit's own BCU (SI by construction) or in a recorded one whose units passed
    :func:`format_problem` (judged on the bulk of the samples: what is left out of range are a
    sensor's outliers, pressure spikes). The bounds are :func:`format_problem`'s, the wheel's taken
    at the highest plausible ground speed (the measured one may be the faulty one); the pressure's
    outliers are counted (:func:`pressure_outliers`)."""
    out = []
    vmax = float(v.max())
    if vmax > SPEED_RANGE[1]:
        out.append(("speed", f"v_meas reaches {vmax:.3g} m/s, above {SPEED_RANGE[1]:g} m/s"))
    r = model.wheel.radius
    w_max = 1.5 * SPEED_RANGE[1] / (0.7 * r) + 30.0
    if float(w.max()) > w_max:
        out.append(("wheel", f"omega_meas reaches {w.max():.3g} rad/s, above {w_max:.4g} rad/s for a {r} m wheel"))
    peak = float(np.abs(p).max())
    if 0.0 < peak < PRESSURE_UNIT_FLOOR and float(np.ptp(p)) > 0.0:
        out.append(("pressure", f"|p_meas| never exceeds {peak:.3g} Pa, below the pressure sensor's own noise"))
    else:
        out += [("pressure", what) for what in pressure_outliers(p, model)]
    return out


def sample_problem(t: np.ndarray, v: np.ndarray, w: np.ndarray, p: np.ndarray, model: ModelParams) -> str | None:
    """Samples no healthy sensor gives (negative speeds, jumps), or ``None``: a faulty sensor or a
    corrupt recording (:mod:`monitor.sensor_checks` tells which sensor)."""
    dt = float((t[-1] - t[0]) / (t.shape[0] - 1))
    vmin = float(v.min())
    if vmin < SPEED_RANGE[0]:
        return f"v_meas falls to {vmin:.3g}, below {SPEED_RANGE[0]:g} m/s"
    if float(w.min()) < WHEEL_SPEED_MIN:
        return f"omega_meas falls to {w.min():.3g}, below {WHEEL_SPEED_MIN:g} rad/s"
    dv = float(np.abs(np.diff(v)).max())
    if dv > MAX_SPEED_STEP + 20.0 * dt:
        k = int(np.abs(np.diff(v)).argmax())
        return f"v_meas jumps by {dv:.3g} m/s between samples {k} and {k + 1} (dropout or corrupt samples)"
    dw = float(np.abs(np.diff(w)).max())
    if dw > MAX_WHEEL_ACCEL * dt + 30.0:
        k = int(np.abs(np.diff(w)).argmax())
        return f"omega_meas jumps by {dw:.3g} rad/s between samples {k} and {k + 1} (dropout or corrupt samples)"
    return None


def energy_problem(energy: float, duration: float) -> str | None:
    """Whether the landing's estimated brake energy is physically impossible (negative)."""
    if not np.isfinite(energy):
        return "the estimated brake energy is not finite"
    if energy < -(ENERGY_SLACK_PER_S * duration + 1e4):
        return f"the estimated brake energy is negative ({energy:.3g} J): inconsistent speed and pressure channels"
    return None
