"""Fit the health-state estimator's calibration: ``brake fit prognostics`` (``--check``).

Healthy PID lives (nominal profile) and run-to-failure lives of the paper's faulty brake
(accelerated wear) of the seeds :data:`FIT_SEEDS`, disjoint from every evaluation seed, are flown
with the HUMS (Archard RUL, no health estimator); :meth:`monitor.prognostics.HealthEstimator.fit`
learns the observer-vs-law calibration from the first and the flagged brakes' wear-rate prior from
the second; the result goes to ``monitor/data/prognostics.json``, which the pipeline loads.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from brake_env.threads import configure_threads

from ..outputs import fit_parser, write_or_check_fit
from . import FIT_SEEDS  # noqa: E402  (the fit seeds of every monitor fit)


def fit_records(seeds=FIT_SEEDS) -> tuple[list[dict], list[dict]]:
    from monitor import HUMSPipeline

    from ..lives import run_lives_with_hums

    # (in lockstep: the records of run_lifetime_with_hums, one by one, but for their elapsed_s)
    lives = [(prof, s, None) for prof in ("nominal", "faulty") for s in seeds]
    recs = dict(run_lives_with_hums(lives, pipeline=HUMSPipeline(prognostics=None)))
    n = len(lives) // 2
    return [recs[j] for j in range(n)], [recs[n + j] for j in range(n)]


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # the kit's thread settings, before any OpenMP runtime starts
    from monitor.prognostics import HealthEstimator

    ap = fit_parser("brake fit prognostics", __doc__, "calibration")
    args = ap.parse_args(argv)
    healthy, faulty = fit_records()
    est = HealthEstimator().fit(healthy, faulty)
    doc = {**est.to_dict(), "fit_seeds": [FIT_SEEDS.start, FIT_SEEDS.stop]}
    path = args.out or Path(str(resources.files("monitor").joinpath("data/prognostics.json")))
    return write_or_check_fit(doc, path, args.check, "prognostics calibration", str(doc["params"]))


if __name__ == "__main__":
    raise SystemExit(main())
