"""Compiled order statistics of the sensor checks (the same values as NumPy's and SciPy's).

A median is an order statistic: the compiled versions pick the very same samples (and, for an
even count, average the same two the same way), so they return bit for bit what
``np.median`` and ``scipy.ndimage.median_filter`` return, at a fraction of the call overhead
(``tests/test_sensor_checks.py`` compares them).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def median(x: np.ndarray) -> float:
    """``np.median(x)`` of a finite 1-D float64 array (NaN for an empty one)."""
    if x.size == 0:
        return np.nan
    return np.median(x)


# a sorting network of 5 values (9 compare-exchanges): min and max only pick values, never change them
_NET5 = ((0, 1), (3, 4), (2, 4), (2, 3), (0, 3), (0, 2), (1, 4), (1, 3), (1, 2))


@nb.njit(cache=True)
def median5_residual(x: np.ndarray) -> np.ndarray:
    """x minus the median of its 5-sample neighbourhood; 0 for the 2 samples at each end (there
    ``median_filter(x, size=5, mode="nearest")`` would pad; the checks do not use them)."""
    n = x.shape[0]
    r = np.zeros(n)
    w = np.empty(5)
    for i in range(2, n - 2):
        for j in range(5):
            w[j] = x[i - 2 + j]
        for a, b in _NET5:
            lo, hi = min(w[a], w[b]), max(w[a], w[b])
            w[a], w[b] = lo, hi
        r[i] = x[i] - w[2]
    return r
