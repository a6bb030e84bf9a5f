"""The physics of many landings at once, laid out for the CPU's SIMD lanes.

:func:`advance_lanes` is :func:`brake_env.kernels.advance` on a set of rows of the batch
arrays ``S (K, N_STATE)`` and ``P (K, N_PARAMS)``, with bit-identical results: it runs the
same operations (:func:`~brake_env.kernels._friction_exp` and
:func:`~brake_env.kernels._substep_ex`), only in another order across landings.

Layout (struct of arrays): the landings are taken in blocks of :data:`LANE_BLOCK`; a block's
physical states and step parameters are copied into one scratch vector, one row of
:data:`LANE_BLOCK` values per quantity (row ``R * LANE_BLOCK + lane``, every offset a
compile-time constant, so the compiler sees that no two rows overlap). Each physics step of a
block is then two loops over its lanes:

1. a scalar pass: the transport delay (each landing's ring buffer in its own state row; only
   for blocks with a friction argument beyond :data:`brake_env.fastexp.FAST_MIN`, also the
   C library's exponential);
2. the step itself, branch-free (every ``if`` a select, the runway patch under each tire too),
   with the exponential :func:`brake_env.fastexp.exp_fast` (the C library's, bit for bit, as
   plain arithmetic), which the compiler vectorizes across lanes (AVX2: 4 landings per
   instruction).

The state leaves the block at the end of the control period; the parameters stay there for a
caller that advances the same block over many control periods (the lockstep lives:
:func:`gather_params` once, then :func:`advance_resident`). Measured on this 2-core machine
(docs/speed.md): 13-18 ns per landing physics step against 39-41 ns one landing at a time; the
seven divisions of a step, each rounded as the single env rounds it, are now the limit.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import kernels as K
from .fastexp import FAST_MIN, exp_fast
from .numba_cache import drop_stale_cache, kernel_sources

# the passes inline kernels' step functions: drop this module's cache when they change
drop_stale_cache(__file__, kernel_sources("kernels", "fastexp"))

LANE_BLOCK = 64
"""Landings per block: the scratch of a block (about 60 rows of 64 doubles, 30 KB) stays in L1."""

_STATE = (K.S_X, K.S_V, K.S_W, K.S_Z, K.S_ZD, K.S_P, K.S_PD, K.S_T, K.S_GAMMA, K.S_ARCHARD,
          K.S_ENERGY, K.S_TB, K.S_MUB, K.S_FZ, K.S_TIRE_E)  # fmt: skip
"""State entries of :func:`brake_env.kernels._load`, in its order (rows 0..14 of a block)."""
_PARAMS = (K.P_DT, K.P_KZ, K.P_CZ, K.P_RBAR, K.P_TH1, K.P_TH2, K.P_TH3, K.P_KB, K.P_REFF,
           K.P_WEARMULT, K.P_WN, K.P_ZETA, K.P_PMAX, K.P_J, K.P_THRUST0, K.P_VT, K.P_DRAG,
           K.P_MASS, K.P_G, K.P_LIFT, K.P_V0, K.P_MUB, K.P_SHAPE_A, K.P_SHAPE_B)  # fmt: skip
"""Parameters of :func:`brake_env.kernels._step_params`, in its order (rows 15..38)."""
STATE_IDX = np.array(_STATE, dtype=np.int64)
PARAM_IDX = np.array(_PARAMS, dtype=np.int64)
NS = len(_STATE)
NQ = len(_PARAMS)
R_Q = NS  # first parameter row
R_EX = R_Q + NQ  # the friction exponential of this physics step (the C library's, when not fast)
R_PIN = R_EX + 1  # the delayed commanded pressure of this physics step, Pa
R_ND = R_PIN + 1  # transport delay, physics steps
R_K = R_ND + 1  # ring-buffer index
R_RWN = R_K + 1  # runway patches of the landing
R_RW = R_RWN + 1  # 4 * RW_MAX rows: patch i (x_start, th1, th2, th3)
assert K.RW_MAX == 3, "_runway is unrolled over three patches"
N_ROWS = R_RW + 4 * K.RW_MAX
BLOCK_SIZE = N_ROWS * LANE_BLOCK
"""Length of one block's scratch vector, float64."""

_JIT = dict(cache=True, error_model="numpy", boundscheck=False)
B = LANE_BLOCK


@nb.njit(**_JIT)
def _gather_state(S, idx, b0, n, W):
    """Copy the states of landings idx[b0:b0+n] (and their delay lines' indices) into W."""
    for lane in range(n):
        i = idx[b0 + lane]
        for r in range(NS):
            W[r * B + lane] = S[i, STATE_IDX[r]]
        W[R_K * B + lane] = S[i, K.S_DIDX]


@nb.njit(**_JIT)
def gather_params(P, idx, b0, n, W):
    """Copy the step parameters of landings idx[b0:b0+n] into the block scratch W: what
    :func:`advance_resident` expects there (no pass writes these rows)."""
    for lane in range(n):
        i = idx[b0 + lane]
        for r in range(NQ):
            W[(R_Q + r) * B + lane] = P[i, PARAM_IDX[r]]
        W[R_ND * B + lane] = P[i, K.P_NDELAY]
        W[R_RWN * B + lane] = P[i, K.P_RW_N]
        for r in range(4 * K.RW_MAX):
            W[(R_RW + r) * B + lane] = P[i, K.P_RW_BASE + r]


@nb.njit(**_JIT)
def _scatter(S, idx, b0, n, W):
    """Copy the block's states back into their rows of S."""
    for lane in range(n):
        i = idx[b0 + lane]
        for r in range(NS):
            S[i, STATE_IDX[r]] = W[r * B + lane]
        S[i, K.S_DIDX] = W[R_K * B + lane]


@nb.njit(**_JIT, inline="always")
def _state(W, lane):
    return (
        W[0 * B + lane], W[1 * B + lane], W[2 * B + lane], W[3 * B + lane], W[4 * B + lane], W[5 * B + lane],
        W[6 * B + lane], W[7 * B + lane], W[8 * B + lane], W[9 * B + lane], W[10 * B + lane], W[11 * B + lane],
        W[12 * B + lane], W[13 * B + lane], W[14 * B + lane],
    )  # fmt: skip


@nb.njit(**_JIT, inline="always")
def _patch(W, lane, j, x, nrw, th):
    """Runway patch j's friction coefficients if it applies at x, else ``th`` (loads, then selects)."""
    b = (R_RW + 4 * j) * B + lane
    start, a1, a2, a3 = W[b], W[b + B], W[b + 2 * B], W[b + 3 * B]
    take = (j < nrw) & (x >= start)
    return (a1 if take else th[0], a2 if take else th[1], a3 if take else th[2])


@nb.njit(**_JIT, inline="always")
def _runway(W, lane):
    """kernels._with_runway as selects: the friction coefficients of the last patch whose start
    the tire (at x, row 0) has passed, else the landing's own (unrolled over the RW_MAX = 3
    patches, no branch: it vectorizes)."""
    x = W[lane]
    nrw = W[R_RWN * B + lane]
    th = (W[(R_Q + 4) * B + lane], W[(R_Q + 5) * B + lane], W[(R_Q + 6) * B + lane])
    th = _patch(W, lane, 0, x, nrw, th)
    th = _patch(W, lane, 1, x, nrw, th)
    return _patch(W, lane, 2, x, nrw, th)


@nb.njit(**_JIT, inline="always")
def _params(W, lane):
    """The step parameters of a lane, with the friction coefficients under its tire (:func:`_runway`)."""
    th1, th2, th3 = _runway(W, lane)
    return (
        W[(R_Q + 0) * B + lane], W[(R_Q + 1) * B + lane], W[(R_Q + 2) * B + lane], W[(R_Q + 3) * B + lane],
        th1, th2, th3,
        W[(R_Q + 7) * B + lane], W[(R_Q + 8) * B + lane], W[(R_Q + 9) * B + lane], W[(R_Q + 10) * B + lane],
        W[(R_Q + 11) * B + lane], W[(R_Q + 12) * B + lane], W[(R_Q + 13) * B + lane], W[(R_Q + 14) * B + lane],
        W[(R_Q + 15) * B + lane], W[(R_Q + 16) * B + lane], W[(R_Q + 17) * B + lane], W[(R_Q + 18) * B + lane],
        W[(R_Q + 19) * B + lane], W[(R_Q + 20) * B + lane], W[(R_Q + 21) * B + lane], W[(R_Q + 22) * B + lane],
        W[(R_Q + 23) * B + lane],
    )  # fmt: skip


@nb.njit(**_JIT)
def _scalar_pass(S, idx, b0, n, W, pcmd, with_exp):
    """Per lane: the delayed pressure (ring buffer in S) and (``with_exp``) the friction
    exponential of the C library."""
    for lane in range(n):
        i = idx[b0 + lane]
        nd = int(W[R_ND * B + lane])
        c = pcmd[b0 + lane]
        if nd > 0:
            k = int(W[R_K * B + lane])
            W[R_PIN * B + lane] = S[i, K.S_DBUF + k]
            S[i, K.S_DBUF + k] = c
            W[R_K * B + lane] = k + 1 if k + 1 < nd else 0
        else:
            W[R_PIN * B + lane] = c
        if with_exp:
            W[R_EX * B + lane] = K._friction_exp(_state(W, lane), _params(W, lane))


@nb.njit(**_JIT, inline="always")
def _put(W, lane, st):
    """Store a lane's state tuple (:func:`brake_env.kernels._substep_ex`'s result) in the block."""
    (W[0 * B + lane], W[1 * B + lane], W[2 * B + lane], W[3 * B + lane], W[4 * B + lane], W[5 * B + lane],
     W[6 * B + lane], W[7 * B + lane], W[8 * B + lane], W[9 * B + lane], W[10 * B + lane], W[11 * B + lane],
     W[12 * B + lane], W[13 * B + lane], W[14 * B + lane]) = st  # fmt: skip


@nb.njit(**_JIT)
def _vector_pass(W, n, fast):
    """The physics step on every lane (vectorized: no call, every branch a select); ``fast``: with
    the exponential (:func:`brake_env.fastexp.exp_fast`), else the one of row R_EX."""
    if fast:
        for lane in range(n):
            st0, q = _state(W, lane), _params(W, lane)
            st = K._substep_ex(st0, q, W[R_PIN * B + lane], exp_fast(K._friction_arg(st0, q)))
            _put(W, lane, st)
    else:
        for lane in range(n):
            st = K._substep_ex(_state(W, lane), _params(W, lane), W[R_PIN * B + lane], W[R_EX * B + lane])
            _put(W, lane, st)


@nb.njit(**_JIT)
def fast_block(W, n):
    """Whether every lane's friction argument -theta2 |lambda| stays in exp_fast's range (|lambda| <= 1)."""
    for lane in range(n):
        top = W[(R_Q + 5) * B + lane]
        for j in range(int(W[R_RWN * B + lane])):
            top = max(top, W[(R_RW + 4 * j + 2) * B + lane])
        if not top <= -FAST_MIN:
            return False
    return True


@nb.njit(**_JIT)
def advance_block(S, P, idx, b0, n, pcmd, nsub, W):
    """:func:`brake_env.kernels.advance` of landings idx[b0:b0+n] (n <= LANE_BLOCK), each with its
    commanded pressure pcmd[b0 + lane] (Pa) for ``nsub`` physics steps; ``W`` a block scratch."""
    gather_params(P, idx, b0, n, W)
    advance_resident(S, idx, b0, n, pcmd, nsub, fast_block(W, n), W)


@nb.njit(**_JIT)
def advance_resident(S, idx, b0, n, pcmd, nsub, fast, W):
    """:func:`advance_block` of a block whose parameters are already in W (:func:`gather_params`
    of the same landings, and ``fast`` = :func:`fast_block` of them): a caller that advances the
    same block over many control steps gathers them once."""
    _gather_state(S, idx, b0, n, W)
    for _ in range(nsub):
        _scalar_pass(S, idx, b0, n, W, pcmd, not fast)
        _vector_pass(W, n, fast)
    _scatter(S, idx, b0, n, W)


@nb.njit(**_JIT)
def advance_block_own(S, P, idx, b0, n, pcmd, W):
    """:func:`advance_block` with each landing's own physics steps per control step (``P_NSUB``):
    the block in lanes when they all agree, else one landing at a time (:func:`kernels.advance`)."""
    nsub = P[idx[b0], K.P_NSUB]
    same = True
    for j in range(b0, b0 + n):
        same = same and P[idx[j], K.P_NSUB] == nsub
    if same:
        advance_block(S, P, idx, b0, n, pcmd, int(nsub), W)
    else:
        for j in range(b0, b0 + n):
            K.advance(S[idx[j]], P[idx[j]], pcmd[j], int(P[idx[j], K.P_NSUB]))


@nb.njit(**_JIT)
def advance_lanes(S, P, idx, m, pcmd, nsub, W):
    """:func:`brake_env.kernels.advance` of the m landings ``idx[:m]`` (rows of S and P), landing
    ``idx[j]`` with commanded pressure ``pcmd[j]``, all for ``nsub`` physics steps; bit for bit the
    single-landing kernel's results. ``W``: scratch of at least :data:`BLOCK_SIZE` float64."""
    for b0 in range(0, m, B):
        advance_block(S, P, idx, b0, min(B, m - b0), pcmd, nsub, W)


def scratch(blocks: int = 1) -> np.ndarray:
    """Scratch for ``blocks`` concurrent blocks (one per thread), each :data:`BLOCK_SIZE` long."""
    return np.zeros((blocks, BLOCK_SIZE))


__all__ = [
    "BLOCK_SIZE", "LANE_BLOCK", "advance_block", "advance_block_own", "advance_lanes", "advance_resident",
    "fast_block", "gather_params", "scratch",
]  # fmt: skip
