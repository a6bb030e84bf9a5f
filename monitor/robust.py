"""Compiled order statistics of the sensor checks (the same values as NumPy's and SciPy's), and
the monitor's compiled finite check (:func:`not_finite`).

A median is an order statistic: the compiled versions pick the very same samples (and, for an
even count, average the same two the same way), so they return bit for bit what
``np.median`` and ``scipy.ndimage.median_filter`` return, at a fraction of the call overhead
(``tests/test_sensor_checks.py`` compares them).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def _select(a, k):
    """The k-th smallest value of ``a`` (0-based), reordering ``a``: Hoare's quickselect with a
    median-of-three pivot (an order statistic: the same value whatever the algorithm)."""
    lo, hi = 0, a.shape[0] - 1
    while hi > lo:
        mid = (lo + hi) // 2
        if a[mid] < a[lo]:
            a[mid], a[lo] = a[lo], a[mid]
        if a[hi] < a[lo]:
            a[hi], a[lo] = a[lo], a[hi]
        if a[hi] < a[mid]:
            a[hi], a[mid] = a[mid], a[hi]
        pivot = a[mid]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return a[k]
    return a[k]


@nb.njit(cache=True)
def _kth(a, k):
    """The k-th smallest value of ``a`` (0-based, ``a`` reordered), and for k > 0 the (k-1)-th."""
    hi = _select(a, k)  # a[:k] now holds the k smallest values
    lo = hi
    if k > 0:
        lo = a[0]
        for i in range(1, k):
            lo = max(lo, a[i])
    return lo, hi


SAMPLE = 128
"""Evenly spaced samples whose order statistics bracket the median (:func:`median`)."""


@nb.njit(cache=True)
def median(x: np.ndarray) -> float:
    """``np.median(x)`` of a finite 1-D float64 array, bit for bit (NaN for an empty one): the
    middle order statistic, or for an even count the mean of the two, as NumPy takes it.

    Order statistics do not depend on the algorithm: two values of an evenly spaced sample
    bracket the median, one branch-free pass counts the values below the bracket and keeps those
    inside it (about a fifth), and quickselect finds the middle ones among those. Should the
    bracket miss them, quickselect runs on all of ``x``.
    """
    n = x.size
    if n == 0:
        return np.nan
    k = n // 2
    if n < 4 * SAMPLE:
        lo, hi = _kth(x.copy(), k)
    else:
        smp = np.empty(SAMPLE)
        for i in range(SAMPLE):
            smp[i] = x[(i * n) // SAMPLE]
        smp.sort()
        p_lo, p_hi = smp[SAMPLE // 2 - 16], smp[SAMPLE // 2 + 15]  # (about 3 sample stds about the middle)
        mid = np.empty(n)
        below, m = 0, 0
        for i in range(n):
            v = x[i]
            below += v < p_lo
            mid[m] = v
            m += (v >= p_lo) & (v <= p_hi)
        if below <= k - 1 and k < below + m:
            lo, hi = _kth(mid[:m], k - below)
        else:
            lo, hi = _kth(x.copy(), k)
    if n % 2:
        return 0.0 + hi  # (np.mean of one value: 0 + x, so -0.0 reads 0.0)
    return (0.0 + lo + hi) / 2.0  # (np.mean of the two: 0 + a + b, over the count)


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


PW_BLOCK = 128
"""NumPy's pairwise-summation block (``PW_BLOCKSIZE`` of its ``loops_utils.h``)."""


@nb.njit(cache=True)
def _block_sum(x, lo, n):
    """NumPy's sum of one block of at most PW_BLOCK values (8 partial sums, then the rest)."""
    if n < 8:
        s = 0.0
        for i in range(lo, lo + n):
            s += x[i]
        return s
    r0, r1, r2, r3 = x[lo], x[lo + 1], x[lo + 2], x[lo + 3]
    r4, r5, r6, r7 = x[lo + 4], x[lo + 5], x[lo + 6], x[lo + 7]
    i = 8
    while i < n - (n % 8):
        j = lo + i
        r0 += x[j]
        r1 += x[j + 1]
        r2 += x[j + 2]
        r3 += x[j + 3]
        r4 += x[j + 4]
        r5 += x[j + 5]
        r6 += x[j + 6]
        r7 += x[j + 7]
        i += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        s += x[lo + i]
        i += 1
    return s


@nb.njit(cache=True)
def pairwise_sum(x: np.ndarray, lo: int, n: int) -> float:
    """``np.sum(x[lo:lo + n])`` of a float64 array, bit for bit: NumPy's pairwise summation (8
    partial sums in a block of up to 128 values; a longer range is halved at a multiple of 8 and
    the halves' sums added). The recursion runs on an explicit stack (numba cannot cache a
    recursive kernel called from another module)."""
    if n <= PW_BLOCK:
        return _block_sum(x, lo, n)
    los, ns, stage = np.empty(64, np.int64), np.empty(64, np.int64), np.zeros(64, np.int64)
    vals = np.empty(64)
    sp, vp = 0, 0
    los[0], ns[0] = lo, n
    while sp >= 0:
        m = ns[sp]
        if m <= PW_BLOCK:
            vals[vp] = _block_sum(x, los[sp], m)
            vp += 1
            sp -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if stage[sp] == 2:  # both halves summed: left + right
            vals[vp - 2] = vals[vp - 2] + vals[vp - 1]
            vp -= 1
            sp -= 1
            continue
        half = stage[sp]
        stage[sp] += 1
        los[sp + 1], ns[sp + 1], stage[sp + 1] = (los[sp], n2, 0) if half == 0 else (los[sp] + n2, m - n2, 0)
        sp += 1
    return vals[0]


@nb.njit(cache=True)
def mean(x: np.ndarray, n: int) -> float:
    """``np.mean(x[:n])`` of a float64 array, bit for bit (NaN for n = 0)."""
    if n == 0:
        return np.nan
    return (0.0 + pairwise_sum(x, 0, n)) / n


_EXP = np.uint64(0x7FF0000000000000)


@nb.njit(cache=True)
def not_finite(x: np.ndarray) -> bool:
    """Whether a contiguous float64 array holds a NaN or an infinity (``not np.all(np.isfinite(x))``):
    a value whose exponent bits are all set, in one branch-free pass that the compiler vectorizes."""
    bits = x.view(np.uint64)
    bad = 0
    for i in range(bits.shape[0]):
        bad += (bits[i] & _EXP) == _EXP
    return bad != 0
