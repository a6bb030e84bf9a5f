"""Estimation quality over the 32-scenario pool: ``brake report quality``.

For every scenario, one landing with the reference PID on a brake at each of
the wear fractions ``--wear`` (default 0, 0.5, 0.9 of gamma_f; seed =
1000 * repetition + scenario index). Compared per landing:

* mean mu_b: the observer's maneuver mean (:attr:`TorqueEstimate.mu_b_mean`)
  against the same statistic computed with the simulator's true torque;
* E_b: the observer's E_b_hat against the simulator's true brake energy
  (integrated at the physics step).

Prints a markdown table (worst case over the wear fractions per scenario) and
optionally writes JSON. Targets (issue 3): |mean mu_b error| <= 0.01 and
|E_b error| <= 3 % in every scenario.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from brake_env import cli

MU_TOL = 0.01
E_TOL = 0.03


def landing_quality(scenario, wear_fraction: float, seed: int) -> dict[str, Any]:
    """Errors of the observer on one landing of ``scenario`` with a brake at ``wear_fraction``."""
    from baselines.fastpath import T_PM, T_TB, simulate_landing
    from brake_env.landing import BrakeCampaign
    from brake_env.wear import BrakeState
    from monitor.observer import TorqueObserver, bench_mu_b_mean

    brake = BrakeState.new()
    brake = BrakeState(gamma=wear_fraction * brake.gamma_f, gamma_f=brake.gamma_f)
    camp = BrakeCampaign(brake=brake)
    res = simulate_landing(camp, np.random.default_rng(seed), scenario)
    tr = res.trace
    obs = TorqueObserver(model=camp.model)
    est = obs.estimate(tr[:, 1], tr[:, 2], tr[:, 3], camp.sim.control_period, scenario.config)
    mu_true = bench_mu_b_mean(tr[:, T_TB], tr[:, T_PM], camp.model.brake.torque_gain, obs.params)
    e_true = res.summary["brake_energy_J"]
    return {
        "scenario": scenario.name,
        "wear_fraction": wear_fraction,
        "seed": seed,
        "mu_b_true": mu_true,
        "mu_b_est": est.mu_b_mean,
        "mu_b_err": est.mu_b_mean - mu_true,
        "mu_b_err_unweighted": est.mu_b_mean_unweighted - float(np.nanmean(tr[1:, 10][~np.isnan(est.mu_b[1:])])),
        "E_true_J": e_true,
        "E_est_J": est.energy,
        "E_err_rel": est.energy / e_true - 1.0,
    }


def run(wear: tuple[float, ...] = (0.0, 0.5, 0.9)) -> list[dict[str, Any]]:
    from brake_env.params import SCENARIOS

    return [landing_quality(sc, w, 1000 * i + sc.index) for sc in SCENARIOS for i, w in enumerate(wear)]


def table(rows: list[dict[str, Any]]) -> str:
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    per = []
    for n in names:
        rs = [r for r in rows if r["scenario"] == n]
        per.append(
            {
                "scenario": n,
                "mu": float(np.mean([r["mu_b_true"] for r in rs])),
                "mu_err": max((r["mu_b_err"] for r in rs), key=abs),
                "e_err": 100 * max((r["E_err_rel"] for r in rs), key=abs),
            }
        )
    cols = [
        ("scenario", "scenario", ""),
        ("mu", "mean mu_b (true)", ".4f"),
        ("mu_err", "worst mean mu_b error", "+.4f"),
        ("e_err", "worst E_b error", lambda v: f"{v:+.2f} %"),
    ]
    out = [cli.markdown_table(per, cols)]
    mu_all = np.array([r["mu_b_err"] for r in rows])
    e_all = np.array([r["E_err_rel"] for r in rows])
    muu = np.array([r["mu_b_err_unweighted"] for r in rows])
    out.append(
        f"\n{len(rows)} landings: mean mu_b error max {np.abs(mu_all).max():.4f}, RMS "
        f"{np.sqrt(np.mean(mu_all**2)):.4f} (target {MU_TOL}); E_b error max {100 * np.abs(e_all).max():.2f} %, "
        f"RMS {100 * np.sqrt(np.mean(e_all**2)):.2f} % (target {100 * E_TOL:.0f} %). "
        f"Unweighted mean of mu_b_hat (for comparison): error max {np.abs(muu).max():.4f}, "
        f"RMS {np.sqrt(np.mean(muu**2)):.4f}."
    )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake report quality", __doc__)
    ap.add_argument("--wear", type=float, nargs="+", default=[0.0, 0.5, 0.9], help="wear fractions gamma/gamma_f")
    ap.add_argument("--json", type=cli.output_file, default=None, help="write the table as JSON")
    ap.add_argument("--markdown", type=cli.output_file, default=None, help="write the markdown table")
    return cli.run(ap, _run, argv)


def _run(args) -> int:
    if any(not (0.0 <= w < 1.0) for w in args.wear):
        raise cli.UsageError("wear fractions must be in [0, 1)")
    rows = run(tuple(args.wear))
    cli.publish(table(rows), rows, args.json, args.markdown)
    ok = all(abs(r["mu_b_err"]) <= MU_TOL and abs(r["E_err_rel"]) <= E_TOL for r in rows)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
