"""The exponential of the physics kernels, in arithmetic the compiler can vectorize.

numba calls the C library's ``exp`` for ``math.exp``: one call per value, which no loop over
landings can vectorize (numba has no vector math library here). :func:`exp_fast` computes the
exponential with the table-driven algorithm of the C library (GNU libc since 2.28, from Arm's
optimized-routines: ``exp(x) = 2^(k/N) exp(r)``, ``N = 128``, a degree-5 polynomial in the
reduced argument ``r``, fused multiply-adds where glibc's x86-64 FMA build fuses them), written
as plain arithmetic, so a loop over lanes vectorizes (table lookups become gathers).

On ``-512 <= x <= 512`` (the argument of the tire friction, ``-theta2 |lambda|``, lies in
``[-theta2, 0]``) it returns bit for bit what glibc's ``exp`` returns on an FMA-capable x86-64 CPU
(``tests/test_fastexp.py`` compares millions of arguments), so the physics is the same whichever
of the two a kernel uses, and the same on every platform (the table is computed here, with
``decimal``, not read from the C library). Outside that range the caller uses ``math.exp``.
"""

from __future__ import annotations

import decimal
import math
import struct

import numba as nb
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

TABLE_BITS = 7
N = 1 << TABLE_BITS
FAST_MIN = -512.0
"""Smallest argument :func:`exp_fast` serves (below it glibc takes its special-case path)."""
FAST_MAX = 512.0


def _bits(d: float) -> int:
    return struct.unpack("<Q", struct.pack("<d", d))[0]


def make_table() -> np.ndarray:
    """``tab[2k+1] = bits(H_k) - k 2^45`` and ``tab[2k] = bits(T_k)`` with ``H_k`` the double
    nearest ``2^(k/N)`` and ``T_k`` its relative rounding error ``(2^(k/N) - H_k) / H_k``, rounded."""
    ctx = decimal.Context(prec=80)
    ln2 = ctx.ln(decimal.Decimal(2))
    tab = np.zeros(2 * N, dtype=np.uint64)
    for k in range(N):
        e = ctx.exp(ctx.multiply(ln2, ctx.divide(decimal.Decimal(k), decimal.Decimal(N))))
        h = float(e)  # (correctly rounded)
        tail = float(ctx.divide(ctx.subtract(e, decimal.Decimal(h)), decimal.Decimal(h)))
        tab[2 * k] = _bits(tail)
        tab[2 * k + 1] = (_bits(h) - (k << (52 - TABLE_BITS))) % (1 << 64)
    return tab


TABLE = make_table()
INV_LN2_N = float.fromhex("0x1.71547652b82fep0") * N  # N / ln 2
NEG_LN2_HI_N = float.fromhex("-0x1.62e42fefa0000p-8")  # -ln 2 / N, high part (exact products with k)
NEG_LN2_LO_N = float.fromhex("-0x1.cf79abc9e3b3ap-47")  # -ln 2 / N, low part
SHIFT = float.fromhex("0x1.8p52")  # rounds to an integer in the last bits
C2 = float.fromhex("0x1.ffffffffffdbdp-2")  # polynomial of exp(r) - 1 - r on |r| <= ln2 / 256
C3 = float.fromhex("0x1.555555555543cp-3")
C4 = float.fromhex("0x1.55555cf172b91p-5")
C5 = float.fromhex("0x1.1111167a4d017p-7")


@intrinsic
def fma(typingctx, a, b, c):
    """a b + c rounded once (LLVM's ``llvm.fma.f64``: the CPU's instruction, or exact in software)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        f = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(f, args)

    return sig, codegen


@intrinsic
def _as_uint64(typingctx, a):
    sig = types.uint64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


@intrinsic
def _as_float64(typingctx, a):
    sig = types.float64(types.uint64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@nb.njit(cache=True, error_model="numpy", inline="always")
def exp_fast(x):
    """e^x for FAST_MIN <= x <= FAST_MAX (outside: not the exponential; see :func:`exp`)."""
    kd = fma(INV_LN2_N, x, SHIFT)  # k = round(x N / ln 2) in the low bits of kd
    ki = _as_uint64(kd)
    kd -= SHIFT
    r = fma(kd, NEG_LN2_LO_N, fma(kd, NEG_LN2_HI_N, x))  # x - k ln2 / N
    r2 = r * r
    idx = np.uint64(2) * (ki % np.uint64(N))
    tail = _as_float64(TABLE[idx])
    scale = _as_float64(TABLE[idx + np.uint64(1)] + (ki << np.uint64(52 - TABLE_BITS)))
    tmp = fma(r2 * r2, fma(r, C5, C4), fma(r2, fma(r, C3, C2), tail + r))
    return fma(scale, tmp, scale)


@nb.njit(cache=True, error_model="numpy", inline="always")
def exp(x):
    """e^x for every x: :func:`exp_fast` on its range, the C library's beyond it."""
    if FAST_MIN <= x <= FAST_MAX:
        return exp_fast(x)
    return math.exp(x)
