"""brake_env.fastexp: the vectorizable exponential is the C library's, bit for bit, on its range."""

from __future__ import annotations

import math
import platform
import struct

import numba as nb
import numpy as np
import pytest

from brake_env import fastexp


def _glibc_fma() -> bool:
    """glibc >= 2.28 on an FMA-capable x86-64 CPU: the libm whose exp fastexp reproduces."""
    libc, ver = platform.libc_ver()
    if libc != "glibc" or platform.machine() != "x86_64":
        return False
    try:
        major, minor = (int(v) for v in ver.split(".")[:2])
        flags = open("/proc/cpuinfo").read()
    except (OSError, ValueError):
        return False
    return (major, minor) >= (2, 28) and " fma" in flags


@nb.njit(cache=True)
def _mismatches(xs):
    bad = 0
    for x in xs:
        if fastexp.exp_fast(x) != math.exp(x):
            bad += 1
    return bad


@nb.njit(cache=True)
def _exp_all(xs, out):
    for i in range(xs.shape[0]):
        out[i] = fastexp.exp(xs[i])


def _samples(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    wide = rng.uniform(fastexp.FAST_MIN, fastexp.FAST_MAX, n)
    friction = -rng.uniform(0.0, 1.0, n) * 10.0 ** rng.uniform(-12, math.log10(500.0), n)  # -theta2 |lambda|
    # arguments next to the half-way points of the reduction, where the rounding of k decides
    k = rng.integers(-128 * 700, 128 * 700, n)
    mid = (k + 0.5) * (math.log(2.0) / 128.0)
    mid = mid * (1.0 + rng.uniform(-1e-15, 1e-15, n))
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 1e-300, -1e-17, 2.0**-54, -(2.0**-54), 1.0, -1.0, -512.0, 512.0])
    return np.concatenate([wide, friction, mid[np.abs(mid) <= 512.0], special])


@pytest.mark.skipif(not _glibc_fma(), reason="needs glibc >= 2.28 on an x86-64 CPU with FMA (the reference exp)")
def test_exp_fast_equals_the_c_library_bit_for_bit():
    xs = _samples(1_000_000, 0)
    assert _mismatches(xs) == 0


def test_exp_is_accurate_and_handles_every_argument():
    xs = _samples(2000, 1)
    out = np.empty_like(xs)
    _exp_all(xs, out)
    ref = np.exp(xs)
    ulp = np.abs(out - ref) / np.spacing(ref)
    assert ulp.max() <= 1.0  # (both within 0.52 ulp of the true value)
    beyond = np.array([-800.0, -600.0, 600.0, 800.0, -np.inf, np.inf, np.nan])
    out = np.empty_like(beyond)
    _exp_all(beyond, out)
    with np.errstate(over="ignore"):
        assert np.array_equal(out, np.exp(beyond), equal_nan=True)


def test_table_is_two_to_the_k_over_n():
    tab = fastexp.make_table()
    assert np.array_equal(tab, fastexp.TABLE)
    for k in (0, 1, 64, 127):
        h = struct.unpack("<d", struct.pack("<Q", (int(tab[2 * k + 1]) + (k << 45)) % (1 << 64)))[0]
        tail = struct.unpack("<d", struct.pack("<Q", int(tab[2 * k])))[0]
        assert h == pytest.approx(2.0 ** (k / 128), rel=1e-16)
        assert abs(tail) < 2.0**-53
    assert tab[1] == struct.unpack("<Q", struct.pack("<d", 1.0))[0] and tab[0] == 0
