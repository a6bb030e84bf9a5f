"""Choose the peak-seeking anti-skid's settings on validation landings: ``brake fit adaptive``.

The settings of :class:`baselines.adaptive.PeakSeekingParams` (search step, observation window,
lock margin) are picked on **validation** landings, never on the 32 test scenarios: N landings
drawn by ``AircraftBrake-v1`` from its randomized training split with reset seeds 200000 + i
(:data:`train.sweeps.VALIDATION_SEED_BASE`, the seeds of ``brake sweep``), each flown by the PID
and by the candidate. A candidate qualifies if it stops every validation landing without a
lock; the score is the mean over runway families of the family's mean stopping distance
relative to the PID's on the same landings (every family weighs the same). The shipped defaults
are the grid's best; ``--check`` exits 1 unless they still are (or tie with the best to a relative
tolerance of 1e-9 on the score, :mod:`brake_env.reproduce`).
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np

from brake_env.reproduce import FIT_RTOL, relative_difference, rtol_text
from brake_env.threads import configure_threads

from ..sweeps import VALIDATION_SEED_BASE, validation_landings

GRID = {"step": (0.005, 0.01, 0.02, 0.03), "window": (0.3, 0.5, 1.0), "lock_margin": (0.05, 0.1)}
"""The settings searched (every combination); the others keep their defaults."""


def _fly(policy, seeds, env) -> dict[int, tuple[str, float, bool]]:
    out = {}
    for s, land in validation_landings(policy, env, seeds):
        d = float(land["stopping_distance_m"]) if land["stopped"] else float("nan")
        out[s] = (str(land["family"]), d, bool(land["locked"]) or not land["stopped"])
    return out


def score(settings: dict, landings: int, pid_runs=None, env=None) -> dict:
    """The candidate ``settings`` on the validation landings: per-family distance ratios to the
    PID, their mean (the score; NaN unless every landing stopped without a lock) and failures."""
    import gymnasium as gym

    import brake_env  # noqa: F401
    from baselines.adaptive import PeakSeekingParams, PeakSeekingPolicy
    from baselines.pid import PIDPolicy

    env = env or gym.make("brake_env/AircraftBrake-v1")
    seeds = range(VALIDATION_SEED_BASE, VALIDATION_SEED_BASE + landings)
    pid_runs = pid_runs or _fly(PIDPolicy(), seeds, env)
    runs = _fly(PeakSeekingPolicy(PeakSeekingParams(**settings)), seeds, env)
    fam: dict[str, list[float]] = {}
    for s in seeds:
        fam.setdefault(runs[s][0], []).append(runs[s][1] / pid_runs[s][1])
    ratios = {f: float(np.mean(v)) for f, v in sorted(fam.items())}
    failures = sum(r[2] for r in runs.values())
    mean = float(np.mean(list(ratios.values()))) if failures == 0 else float("nan")
    return {"settings": settings, "score": mean, "failures": failures, "families": ratios}


def search(landings: int = 128, grid: dict | None = None, log=print) -> list[dict]:
    """Every combination of ``grid`` scored (:func:`score`), best (lowest score) first."""
    import gymnasium as gym

    import brake_env  # noqa: F401
    from baselines.pid import PIDPolicy

    grid = grid or GRID
    env = gym.make("brake_env/AircraftBrake-v1")
    seeds = range(VALIDATION_SEED_BASE, VALIDATION_SEED_BASE + landings)
    pid_runs = _fly(PIDPolicy(), seeds, env)
    rows = []
    for values in itertools.product(*grid.values()):
        r = score(dict(zip(grid, values, strict=True)), landings, pid_runs, env)
        log(f"{r['settings']}: score {r['score']:.4f}, failures {r['failures']}")
        rows.append(r)
    return sorted(rows, key=lambda r: (np.isnan(r["score"]), r["score"]))


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # the kit's thread settings, before any OpenMP runtime starts
    from baselines.adaptive import PeakSeekingParams

    ap = argparse.ArgumentParser(prog="brake fit adaptive", description=__doc__)
    ap.add_argument("--landings", type=int, default=128, help="validation landings (default 128)")
    ap.add_argument(
        "--check",
        action="store_true",
        help="exit 1 unless the shipped defaults are the grid's best (or tie with it to a relative tolerance of "
        f"{rtol_text(FIT_RTOL)} on the score)",
    )
    args = ap.parse_args(argv)
    if args.landings < 1:
        ap.error("--landings must be >= 1")
    rows = search(args.landings)
    best = rows[0]
    shipped = {k: getattr(PeakSeekingParams(), k) for k in GRID}
    print(f"best: {best['settings']} (score {best['score']:.4f}; per family {best['families']})")
    print(f"shipped defaults: {shipped}")
    if args.check:
        ok, why = shipped_is_best(rows, shipped)
        print(why)
        return 0 if ok else 1
    return 0


def shipped_is_best(rows: list[dict], shipped: dict, rtol: float = FIT_RTOL) -> tuple[bool, str]:
    """Whether the ``shipped`` settings are the best of the scored ``rows`` (:func:`search`'s, best
    first), and why: the best, or tied with the best to the relative tolerance ``rtol`` (two scores
    that are the same number on one machine may differ in the last bits on another)."""
    best = rows[0]
    if best["settings"] == shipped:
        return True, "the shipped defaults are the grid's best"
    mine = next((r for r in rows if r["settings"] == shipped), None)
    if mine is None or not np.isfinite(mine["score"]) or not np.isfinite(best["score"]):
        return False, f"the shipped defaults are NOT the grid's best (best {best['settings']})"
    rel = relative_difference(float(mine["score"]), float(best["score"]))
    if rel <= rtol:
        return True, (
            f"the shipped defaults tie with the grid's best {best['settings']}: scores {mine['score']!r} and "
            f"{best['score']!r}, relative difference {rel:.2e} (tolerance {rtol_text(rtol)})"
        )
    return False, (
        f"the shipped defaults are NOT the grid's best: score {mine['score']!r} against {best['score']!r} of "
        f"{best['settings']}, relative difference {rel:.2e} (tolerance {rtol_text(rtol)})"
    )


if __name__ == "__main__":
    raise SystemExit(main())
