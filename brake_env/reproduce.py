"""The one comparison of every ``--check``: is a shipped file reproduced by a fresh computation?

Calibrations, fits and tables (``brake fit calibrate [--task] --check``, ``brake fit characterize --check``,
``brake fit sensors --check``, ``brake fit prognostics --check``,
``brake fit adaptive --check``) recompute what the kit ships and compare it with
:func:`compare`: the two documents must have the same structure (the same keys, list lengths,
strings, booleans, integers and ``null`` s, exactly), and every floating-point number must agree to
a stated **relative tolerance** ``|fresh - shipped| <= rtol * max(|fresh|, |shipped|)`` (NaN
equals NaN). The kit is bit for bit identical between its own paths on one machine; across
machines, CPUs and BLAS kernels round linear algebra and reductions differently in the last bits
(a least-squares coefficient moved by 4e-14 relative on another 2-core machine), which is not a
failure to reproduce. A check that fails names each differing field with its shipped and fresh
values and their relative difference.

Tolerances: :data:`FIT_RTOL` (1e-9) for fits of pure floating point (least squares, means,
quantiles, the calibrations' fixed iterations); :data:`ITERATIVE_RTOL` (1e-6) for the nominal
wear model's EM fit (``sklearn`` GaussianMixture, stopped by its own convergence tolerance).
Measured: one ulp on every input (3 random perturbations) moves the health estimator's
least-squares fit by at most 8e-14 relative and the GMM by 6e-15 (the shipped fits reproduce
bit for bit on the machine that made them); the GMM's wider tolerance covers EM stopping an
iteration earlier or later under another rounding.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

FIT_RTOL = 1e-9
"""Relative tolerance of a ``--check`` of a fit of pure floating point (no iteration to a tolerance)."""
ITERATIVE_RTOL = 1e-6
"""Relative tolerance of a ``--check`` of a fit that iterates to its own tolerance (the GMM's EM)."""


def rtol_text(rtol: float) -> str:
    """A tolerance as the docs write it: ``1e-9``, ``1e-6``, ``0.001``."""
    return f"{rtol:g}".replace("e-0", "e-").replace("e+0", "e+")


@dataclass(frozen=True)
class Difference:
    """One field of a ``--check`` that differs: its path (``params.c0``), both values, and the
    relative difference (None where the field must match exactly: structure, strings, integers)."""

    field: str
    shipped: Any
    fresh: Any
    rel: float | None = None

    def __str__(self) -> str:
        if self.rel is None:
            return f"{self.field}: shipped {self.shipped!r}, fresh {self.fresh!r} (must match exactly)"
        return f"{self.field}: shipped {self.shipped!r}, fresh {self.fresh!r}, relative difference {self.rel:.2e}"


def relative_difference(a: float, b: float) -> float:
    """``|a - b| / max(|a|, |b|)``; 0 for equal values (both 0, both NaN, the same infinity), inf
    when only one is NaN or infinite."""
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def _plain(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    if isinstance(x, tuple):
        return list(x)
    return x


def _walk(shipped: Any, fresh: Any, field: str) -> Iterator[tuple[str, Any, Any, float | None]]:
    """(field, shipped, fresh, relative difference or None for an exact mismatch) of every leaf
    that is not identical, plus every float leaf (relative difference possibly 0)."""
    a, b = _plain(shipped), _plain(fresh)
    name = field or "(document)"
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b), key=str):
            sub = f"{field}.{k}" if field else str(k)
            if k not in b:
                yield sub, a[k], "(missing)", None
            elif k not in a:
                yield sub, "(missing)", b[k], None
            else:
                yield from _walk(a[k], b[k], sub)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            yield f"{name} (length)", len(a), len(b), None
        else:
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                yield from _walk(x, y, f"{field}[{i}]")
    elif (isinstance(a, float) or isinstance(b, float)) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in (a, b)
    ):  # a float on either side: numbers to the tolerance (two ints must be equal)
        yield name, a, b, relative_difference(float(a), float(b))
    elif type(a) is not type(b) or a != b:
        yield name, a, b, None


@dataclass(frozen=True)
class Comparison:
    """The outcome of :func:`compare`: the differing fields and the largest relative difference of
    any float field (0 when bit for bit equal)."""

    rtol: float
    differences: tuple[Difference, ...]
    worst: float
    worst_field: str | None

    @property
    def ok(self) -> bool:
        return not self.differences

    def report(self, what: str, source: str) -> str:
        """The lines a ``--check`` prints: reproduced within the tolerance, or each differing field."""
        tol = f"relative tolerance {rtol_text(self.rtol)}"
        if self.ok:
            how = "bit for bit" if self.worst == 0.0 else f"largest relative difference {self.worst:.2e}"
            how += "" if self.worst_field is None or self.worst == 0.0 else f" ({self.worst_field})"
            return f"{what} reproduced ({how}; {tol})"
        lines = [f"{source} differs from a fresh fit ({len(self.differences)} field(s) beyond the {tol}):"]
        return "\n".join(lines + [f"  {d}" for d in self.differences])


def compare(shipped: Any, fresh: Any, rtol: float = FIT_RTOL) -> Comparison:
    """Compare a shipped document with a fresh one (see the module docstring); ``rtol`` >= 0."""
    if not (isinstance(rtol, (int, float)) and math.isfinite(rtol) and rtol >= 0):
        raise ValueError(f"rtol must be a finite number >= 0, got {rtol!r}")
    diffs, worst, worst_field = [], 0.0, None
    for field, a, b, rel in _walk(shipped, fresh, ""):
        if rel is None or rel > rtol:
            diffs.append(Difference(field, a, b, rel))
        if rel is not None and rel > worst:
            worst, worst_field = rel, field
    return Comparison(float(rtol), tuple(diffs), worst, worst_field)


def check(shipped: Any, fresh: Any, rtol: float, what: str, source: str) -> int:
    """Print :meth:`Comparison.report` and return a ``--check`` exit status (0 reproduced, 1 not)."""
    c = compare(shipped, fresh, rtol)
    print(c.report(what, source))
    return 0 if c.ok else 1


__all__ = [
    "FIT_RTOL",
    "ITERATIVE_RTOL",
    "Comparison",
    "Difference",
    "check",
    "compare",
    "relative_difference",
    "rtol_text",
]
