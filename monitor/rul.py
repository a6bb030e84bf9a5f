"""Health monitoring (paper 3.1): Archard wear metric from the measured signals and the RUL.

d gamma = P_b omega R_eff dt (paper eq. 8) accumulated from the *measured*
pressure and wheel speed (sensor noise included: the product of the two
independent zero-mean noises has zero mean, so the noise is not clipped, which
would bias gamma); RUL = (gamma_f - gamma) / gamma_f clipped to [0, 1] (eq. 9),
with gamma_f the calibrated end-of-life threshold (``brake_env/data/calibration.json``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from brake_env.wear import calibration


@nb.njit(cache=True)
def archard_increment(p_meas, w_meas, r_eff, dt):
    """Trapezoidal sum of P_b omega R_eff dt over one landing's samples, Pa m."""
    g = 0.0
    for k in range(1, p_meas.shape[0]):
        g += 0.5 * (p_meas[k - 1] * w_meas[k - 1] + p_meas[k] * w_meas[k])
    return g * r_eff * dt


def default_gamma_f() -> float:
    """The calibrated end-of-life threshold gamma_f, Pa m."""
    return float(calibration()["gamma_f"])


def rul_from_gamma(gamma: float, gamma_f: float) -> float:
    """RUL = (gamma_f - gamma)/gamma_f clipped to [0, 1] (paper eq. 9)."""
    if not (np.isfinite(gamma_f) and gamma_f > 0):
        raise ValueError(f"gamma_f must be finite and > 0 Pa m, got {gamma_f!r}")
    return float(min(1.0, max(0.0, (gamma_f - gamma) / gamma_f)))
