"""The benchmark's statistics: the metrics, per-(seed, scenario) score matrices, the IQM with
rliable's stratified bootstrap CIs, the probability of improvement, per-family rows.

Why rliable and not ``scipy.stats.bootstrap``: the IQM, the stratified (per-task) bootstrap,
the probability of improvement and performance profiles are rliable's reference
implementations (Agarwal et al., NeurIPS 2021), which RL papers cite; scipy's bootstrap has
no stratified-over-tasks resampling. rliable 1.2 imports ``arch``, which breaks under
pandas 3, hence the ``pandas<3`` pin of the ``[benchmark]`` extra.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from brake_env.splits import FRICTION_ORDER

METRICS = {
    # name: (record key or callable, higher is better)
    "stop_rate": ("stopped", True),
    "lock_rate": ("locked", False),
    "stopping_distance_m": ("stopping_distance_m", False),
    "stopping_time_s": ("stopping_time_s", False),
    "time_above_high_slip_s": ("time_above_high_slip_s", False),
    "brake_life_used_pct": ("life_used_pct", False),
    "tire_life_used_pct": ("tire_life_used_pct", False),
    "return": ("return", True),
}
STOPPED_ONLY = ("stopping_distance_m", "stopping_time_s")
WEAR_METRICS = ("stop_rate", "lock_rate", "stopping_distance_m", "brake_life_used_pct", "tire_life_used_pct", "return")
RELATIVE = ("stopping_distance_m", "stopping_time_s", "brake_life_used_pct", "tire_life_used_pct")


def _metric(records: list[dict], name: str) -> float:
    key, _ = METRICS[name]
    rs = [r for r in records if r["stopped"]] if name in STOPPED_ONLY else records
    if not rs:
        return float("nan")
    return float(np.mean([float(r[key]) for r in rs]))


def score_matrix(records: list[dict], seeds: list[int], name: str, scenarios: list[str]) -> np.ndarray:
    """(seeds x scenarios) of a metric (mean over episodes and wears; NaN where undefined)."""
    m = np.full((len(seeds), len(scenarios)), np.nan)
    for i, s in enumerate(seeds):
        for j, sc in enumerate(scenarios):
            m[i, j] = _metric([r for r in records if r["seed"] == s and r["scenario"] == sc], name)
    return m


def _rliable():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rliable's imports (arch, seaborn) warn about their own deps
        from rliable import library as rly
        from rliable import metrics
    return rly, metrics


def _quiet_estimates(rly, score_dict: dict, func, reps: int, random_state=None):
    """``rliable.library.get_interval_estimates`` (percentile, 95 %), reproducible: rliable 1.2's
    stratified bootstraps draw their indices from NumPy's *global* generator (``np.random.choice``),
    whatever ``random_state`` says, so it is seeded with 0 here and restored afterwards."""
    import warnings

    state = np.random.get_state()
    np.random.seed(0)
    try:
        with warnings.catch_warnings():  # arch: "random_state is deprecated"
            warnings.simplefilter("ignore", FutureWarning)
            return rly.get_interval_estimates(score_dict, func, reps=reps, random_state=random_state)
    finally:
        np.random.set_state(state)


def relative_to(matrix: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per-scenario ratio to the reference's mean over its runs (1 = as the reference)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return matrix / np.nanmean(reference, axis=0, keepdims=True)


def iqm_ci(matrix: np.ndarray, reps: int = 2000) -> dict[str, float]:
    """IQM and mean over all (run, task) scores, each with a 95 % stratified bootstrap CI (rliable).

    Both, because the IQM drops the best and worst quarter of the scores: for a rate that is 1 in
    most scenarios (stops) it is 1 even when some landings fail; the mean shows them."""
    rly, metrics = _rliable()

    cols = ~np.isnan(matrix).any(axis=0)  # scenarios where the metric is defined for every run
    nan = float("nan")
    if not cols.any():
        return {"iqm": nan, "ci_low": nan, "ci_high": nan, "mean": nan, "mean_ci_low": nan, "mean_ci_high": nan,
                "n_tasks": 0}  # fmt: skip
    x = matrix[:, cols]

    def both(s):
        return np.array([metrics.aggregate_iqm(s), metrics.aggregate_mean(s)])

    point, interval = _quiet_estimates(rly, {"a": x}, both, reps=reps, random_state=np.random.RandomState(0))
    return {
        "iqm": float(point["a"][0]),
        "ci_low": float(interval["a"][0, 0]),
        "ci_high": float(interval["a"][1, 0]),
        "mean": float(point["a"][1]),
        "mean_ci_low": float(interval["a"][0, 1]),
        "mean_ci_high": float(interval["a"][1, 1]),
        "n_tasks": int(cols.sum()),
    }


def probability_of_improvement(x: np.ndarray, y: np.ndarray, reps: int = 2000) -> dict[str, float]:
    """P(agent > PID) over scenarios (rliable), with its 95 % stratified bootstrap CI."""
    rly, metrics = _rliable()

    cols = ~(np.isnan(x).any(axis=0) | np.isnan(y).any(axis=0))
    if not cols.any():
        return {"p": float("nan"), "ci_low": float("nan"), "ci_high": float("nan")}
    pair = {"a,b": (x[:, cols], y[:, cols])}
    point, interval = _quiet_estimates(
        rly, pair, metrics.probability_of_improvement, reps=reps, random_state=np.random.RandomState(0)
    )
    lo, hi = np.ravel(interval["a,b"])[:2]
    return {"p": float(point["a,b"]), "ci_low": float(lo), "ci_high": float(hi)}


def family_rows(records: list[dict], seeds: list[int]) -> list[dict]:
    """Per runway family: each metric's mean over seeds of the per-seed family means."""
    rows = []
    for fam in FRICTION_ORDER:
        row: dict[str, Any] = {"family": fam}
        for name in METRICS:
            vals = [_metric([r for r in records if r["seed"] == s and r["family"] == fam], name) for s in seeds]
            vals = [v for v in vals if np.isfinite(v)]
            row[name] = float(np.mean(vals)) if vals else float("nan")
        rows.append(row)
    return rows
