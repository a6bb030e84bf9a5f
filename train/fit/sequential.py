"""Fit the sequential detector's calibration: ``brake fit sequential`` (``--check``).

Healthy PID lives (nominal profile) of the seeds :data:`~train.fit.FIT_SEEDS`
(disjoint from every evaluation seed) are flown with the HUMS; the tested landings' residual
mu_b_hat - E[mu_b | c_e] (the shipped nominal GMM) gives the bias and sigma of
:class:`monitor.detector.SequentialParams`, and :func:`monitor.detector.cusum_threshold` the
CUSUM threshold for the Z-test's false-alarm rate per landing (alpha 1e-5). The document also
records the residual's lag-1 autocorrelation (the CUSUM assumes white residuals) and the fit
lives' largest CUSUM statistic (below the threshold: no false alarm on them). The result goes to
``monitor/data/sequential.json``, which the pipeline loads.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from brake_env.threads import configure_threads

from ..outputs import fit_parser, write_or_check_fit
from . import FIT_SEEDS

DRIFT = 1.0
"""CUSUM reference value, in sigma: of 0.25-1.25 the one that flags a ``mu_ramp`` soonest at
alpha 1e-5 (Monte Carlo of the ramp's signal, about 0.36 sigma per landing)."""
ALPHA = 1e-5


def residuals(records: list[dict], model) -> list[np.ndarray]:
    """Per life: the tested landings' mu_b_hat - E[mu_b | c_e]."""
    out = []
    for r in records:
        res = [float(m) - model.expected_mu_b(float(c))
               for c, m, t in zip(r["c_e_est"], r["mu_b_est"], r["tested"], strict=True)
               if t and m is not None and np.isfinite(m)]  # fmt: skip
        out.append(np.asarray(res))
    return out


def fit(records: list[dict], alpha: float = ALPHA, drift: float = DRIFT) -> dict:
    """The calibration document of healthy lifetime records."""
    from monitor.detector import SEQUENTIAL_FORMAT, SequentialDetector, SequentialParams, cusum_threshold
    from monitor.gmm import NominalWearModel

    model = NominalWearModel.load()
    per_life = residuals(records, model)
    r = np.concatenate(per_life)
    if r.size < 10:
        raise ValueError("fit needs healthy lives with at least 10 tested landings")
    params = SequentialParams(float(r.mean()), float(r.std()), drift, alpha, cusum_threshold(alpha, drift))
    det = SequentialDetector(params, model)
    peak = 0.0
    for rec in records:
        det.reset()
        for c, m, t in zip(rec["c_e_est"], rec["mu_b_est"], rec["tested"], strict=True):
            if t and m is not None and np.isfinite(m):
                peak = max(peak, det.update(float(c), float(m)).statistic)
    d = [x - r.mean() for x in per_life if x.size > 2]
    rho = float(sum(np.dot(x[:-1], x[1:]) for x in d) / sum(np.dot(x, x) for x in d))
    return {
        "format": SEQUENTIAL_FORMAT,
        "params": params.to_dict(),
        "fit_seeds": [FIT_SEEDS.start, FIT_SEEDS.stop],
        "n_landings": int(r.size),
        "lag1_autocorrelation": rho,
        "max_statistic_fit_lives": float(peak),
    }


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # the kit's thread settings, before any OpenMP runtime starts
    from monitor import HUMSPipeline

    from ..lives import run_lifetime_with_hums

    ap = fit_parser("brake fit sequential", __doc__, "calibration")
    args = ap.parse_args(argv)
    healthy = [run_lifetime_with_hums("nominal", s, pipeline=HUMSPipeline(prognostics=None)) for s in FIT_SEEDS]
    doc = fit(healthy)
    path = args.out or Path(str(resources.files("monitor").joinpath("data/sequential.json")))
    return write_or_check_fit(doc, path, args.check, "sequential detector calibration", str(doc["params"]))


if __name__ == "__main__":
    raise SystemExit(main())
