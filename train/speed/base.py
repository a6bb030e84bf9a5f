"""What every figure of ``brake speed`` shares: the :class:`Figure` record, best-of-N timing, the
machine's description and the markdown table."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from brake_env import cli

VECTOR_SIZES = (16, 256, 1024, 4096)
STEP_ACTION = -1.0
"""Constant action of the step-rate figures: brake released, so no landing ends during the
measurement and the figure is the step itself. (A constant *braking* command would let the
pressure rate decay into subnormal floats after a few seconds, which slows the physics about
3x: see docs/speed.md.)"""
ENDS_ACTIONS = (-1.0, 0.0)
"""Range of the uniform random actions (fresh every step, like an untrained policy) of the
figure *with* landing ends: many landings lock within a second, and each end costs a Python
reset (pack_params, summary, info) of that sub-env."""


@dataclass
class Figure:
    name: str
    value: float
    unit: str
    reference: str | None = None
    reference_value: float | None = None
    ratio: float | None = None
    note: str = ""


def _best_time(fn: Callable[[int], None], n: int, repeats: int) -> float:
    """Best wall time of ``fn(n)`` over ``repeats`` runs, divided by n (seconds per unit)."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t)
    return best / n


def _best_times(runs: list[tuple[Callable[[int], None], int]], repeats: int) -> list[float]:
    """Best time per unit of each ``(fn, n)``, the runs interleaved round-robin.

    Interleaving spreads a burst of load from other processes over all the runs
    instead of charging it to whichever was being measured, so ratios stay fair.
    """
    best = [float("inf")] * len(runs)
    for _ in range(repeats):
        for j, (fn, n) in enumerate(runs):
            t = time.perf_counter()
            fn(n)
            best[j] = min(best[j], (time.perf_counter() - t) / n)
    return best


def machine_info() -> dict:
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        threading_layer = numba.threading_layer()
    except ValueError:
        threading_layer = "not initialized"
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "numba_threading_layer": threading_layer,
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "platform": platform.platform(),
    }


# ---- report ----------------------------------------------------------------------------------
def _fmt(x: float | None) -> str:
    if x is None:
        return ""
    if abs(x) >= 1e5:
        return f"{x:.3g}"
    if abs(x) >= 100:
        return f"{x:.0f}"
    if abs(x) >= 10:
        return f"{x:.1f}"
    return f"{x:.3g}"


def markdown_table(figs: list[Figure]) -> str:
    cols = [
        ("name", "figure", ""),
        ("value", "value", _fmt),
        ("unit", "unit", ""),
        ("reference", "reference", ""),
        ("reference_value", "reference value", _fmt),
        ("ratio", "ratio", _fmt),
        ("note", "notes", ""),
    ]
    return cli.markdown_table([asdict(f) for f in figs], cols)
