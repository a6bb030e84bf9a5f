"""brake_env.lanes: the struct-of-arrays lane kernel gives kernels.advance's results bit for bit."""

from __future__ import annotations

import numba as nb
import numpy as np
import pytest

from brake_env import kernels as K
from brake_env import lanes
from brake_env.env import AircraftBrakeEnv


@nb.njit(cache=True)
def _one_by_one(S, P, idx, m, pcmd, nsub):
    for j in range(m):
        K.advance(S[idx[j]], P[idx[j]], pcmd[j], nsub)


def _batch(n, seed, faults=None, substeps=None):
    envs = [AircraftBrakeEnv(faults=faults(i) if faults else None, substeps=substeps) for i in range(n)]
    for i, e in enumerate(envs):
        e.reset(seed=seed + i)
    S = np.stack([e.campaign.state for e in envs])
    P = np.stack([e.campaign.params for e in envs])
    return S, P


def _compare(S, P, steps, seed, subset=None):
    rng = np.random.default_rng(seed)
    S1, S2 = S.copy(), S.copy()
    W = lanes.scratch()[0]
    n = S.shape[0]
    nsub = int(P[0, K.P_NSUB])
    for _ in range(steps):
        idx = np.arange(n) if subset is None else rng.permutation(n)[:subset]
        pcmd = rng.uniform(0.0, P[0, K.P_PMAX], idx.size)
        _one_by_one(S1, P, idx, idx.size, pcmd, nsub)
        lanes.advance_lanes(S2, P, idx, idx.size, pcmd, nsub, W)
    assert np.array_equal(S1, S2)
    return S1


def test_lanes_equal_the_single_landing_kernel():
    S, P = _batch(150, 0)  # 2 full blocks and a partial one
    out = _compare(S, P, 400, 1)
    assert np.all(out[:, K.S_T] > 0.3) and np.any(out[:, K.S_W] == 0.0)  # ran far enough to lock wheels


def test_lanes_on_a_changing_subset_of_rows():
    S, P = _batch(90, 5)
    _compare(S, P, 200, 2, subset=37)


def test_lanes_with_runway_patches_slow_valves_and_a_steep_runway():
    def faults(i):
        return (
            ("runway_patches:patches=30/ice;80/wet_asphalt" if i % 3 == 0 else "slow_valve:onset_time=0.1")
            if i % 2
            else None
        )

    S, P = _batch(70, 9, faults)
    P[::5, K.P_TH2] = 900.0  # beyond fastexp's range: those blocks take the C library's exp
    P[::7, K.P_NDELAY] = 0.0  # no transport delay
    _compare(S, P, 300, 3)


def test_lanes_with_other_substeps():
    S, P = _batch(20, 3, substeps=3)
    _compare(S, P, 200, 4)


def test_scratch_layout():
    assert lanes.scratch(3).shape == (3, lanes.BLOCK_SIZE)
    assert lanes.N_ROWS * lanes.LANE_BLOCK == lanes.BLOCK_SIZE
    with pytest.raises(ValueError):
        lanes.scratch(-1)
