"""``brake fit characterize``: the nominal wear model from bench run-to-failure lifetimes (paper 2.3).

Runs ``--lifetimes`` nominal lifetimes (seeds ``--seed0``..; distinct from the
evaluation seeds 0..49 of ``brake life``) with the reference PID, collects
after every landing the pair (cumulative *true* brake energy c_e, maneuver
mean mu_b from the *true* torque: the paper's test bench), fits the
4-component full-covariance GMM and writes it (default: the file shipped in
the package, ``monitor/data/nominal_gmm.json``). ``--check`` compares with the
shipped file instead (relative tolerance 1e-6 on every parameter, :mod:`brake_env.reproduce`).
"""

from __future__ import annotations

import json
import math
import sys
from multiprocessing import get_context

import numpy as np

from brake_env import cli, reproduce
from monitor.gmm import NominalWearModel, shipped_model_path
from monitor.observer import ObserverParams, bench_mu_b_mean

DEFAULT_LIFETIMES = 16
DEFAULT_SEED0 = 20000
CHECK_RTOL = reproduce.ITERATIVE_RTOL
"""``--check``'s relative tolerance on every GMM parameter (EM stops at its own tolerance)."""


def bench_pairs(seed: int, params: ObserverParams | None = None) -> np.ndarray:
    """(c_e [J], mean mu_b) of every landing of one nominal bench lifetime, (n, 2)."""
    from baselines.fastpath import T_PM, T_TB
    from baselines.lifetime import iter_lifetime
    from brake_env.params import ModelParams

    kb = ModelParams().brake.torque_gain
    out = []
    for summ, res in iter_lifetime("nominal", seed, record=True):
        mu = bench_mu_b_mean(res.trace[:, T_TB], res.trace[:, T_PM], kb, params)
        if np.isfinite(mu):
            out.append((summ["cumulative_energy_J"], mu))
    return np.array(out)


def collect(seeds: list[int], processes: int = 1) -> np.ndarray:
    """Bench pairs of all lifetimes, concatenated in seed order."""
    if processes > 1:
        from ..backends import pool_context

        with get_context(pool_context()).Pool(processes) as pool:
            parts = pool.map(bench_pairs, seeds)
    else:
        parts = [bench_pairs(s) for s in seeds]
    return np.concatenate(parts)


def characterize(
    lifetimes: int = DEFAULT_LIFETIMES, seed0: int = DEFAULT_SEED0, processes: int = 1
) -> NominalWearModel:
    seeds = list(range(seed0, seed0 + lifetimes))
    x = collect(seeds, processes)
    m = NominalWearModel.fit(x[:, 0], x[:, 1], n_components=4, seed=0)
    meta = {
        "produced_by": "brake-characterize (train/characterize.py)",
        "profile": "nominal",
        "seeds": seeds,
        "n_pairs": int(x.shape[0]),
        "torque": "true (test bench)",
        "fit": "sklearn GaussianMixture(4, full, random_state=0, n_init=5) on standardized data",
    }
    return NominalWearModel(m.weights, m.means, m.covariances, meta)


def _params(m: NominalWearModel) -> dict[str, list]:
    return {"weights": m.weights.tolist(), "means": m.means.tolist(), "covariances": m.covariances.tolist()}


def compare(a: NominalWearModel, b: NominalWearModel, rtol: float = CHECK_RTOL) -> float:
    """Largest relative difference between two models' parameters (inf if their shapes differ)."""
    c = reproduce.compare(_params(a), _params(b), rtol)
    return math.inf if any(d.rel is None for d in c.differences) else c.worst


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake fit characterize", __doc__)
    ap.add_argument("--lifetimes", type=cli.positive_int, default=DEFAULT_LIFETIMES, help="nominal bench lifetimes")
    ap.add_argument("--seed0", type=cli.nonneg_int, default=DEFAULT_SEED0, help="first seed")
    cli.add_processes(ap, default=2)
    ap.add_argument("--out", type=cli.output_file, default=None, help="output path (default: the shipped file)")
    ap.add_argument(
        "--check",
        action="store_true",
        help=f"compare with the shipped file, write nothing: exit 1 unless every parameter agrees to a relative "
        f"tolerance of {reproduce.rtol_text(CHECK_RTOL)}",
    )
    return cli.run(ap, _run, argv)


def _run(args) -> int:
    m = characterize(args.lifetimes, args.seed0, args.processes)
    if args.check:
        shipped = NominalWearModel.load()
        where = str(shipped_model_path())
        return reproduce.check(_params(shipped), _params(m), CHECK_RTOL, "nominal wear model", where)
    out = args.out or shipped_model_path()
    m.save(out)
    print(json.dumps(m.to_dict()["components"], indent=1), file=sys.stderr)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
