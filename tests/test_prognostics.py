"""The health-state estimator (ProgPy model + UKF): Archard's RUL on a healthy brake, the true
wear on the paper's faulty brake, with an interval that covers it; prognostics metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from monitor.prognostics import HealthEstimator, brake_wear_model, prognostics_metrics


def test_healthy_lives_keep_the_archard_rul():
    from train.lives import run_lifetime_with_hums

    r = run_lifetime_with_hums("nominal", 5)
    assert r["flags"] == [] and r["rul_est"] == r["rul_archard"]
    assert r["rul_low"] == r["rul_est"] == r["rul_high"] and set(r["wear_rate"]) == {1.0}


@pytest.mark.parametrize("seed", [2, 9])
def test_the_faulty_brake_rul_follows_the_true_wear(seed):
    from train.lives import run_lifetime_with_hums

    r = run_lifetime_with_hums("faulty", seed)
    arch = np.abs(np.asarray(r["rul_archard"]) - np.asarray(r["rul_true"]))
    assert arch.max() > 0.35  # what the paper's RUL does
    assert r["rul_err_max_after_detection"] <= 0.10 and r["rul_interval_coverage"] >= 0.9
    assert r["wear_rate"][-1] == pytest.approx(2.08, abs=0.25)  # the fault's multiplier (calibration: 2.076)
    k = r["first_flag"] - 1
    assert r["wear_rate"][k - 1] == 1.0 and r["rul_low"][k] < r["rul_est"][k] < r["rul_high"][k]
    lo, hi = np.asarray(r["rul_landings_low"][k:]), np.asarray(r["rul_landings_high"][k:])
    assert np.all(lo <= np.asarray(r["rul_landings"][k:]) + 1e-9) and np.all(hi >= lo)


def test_the_progpy_model():
    est = HealthEstimator.load()
    m = brake_wear_model(est.params_)
    x = m.StateContainer({"w": 0.5, "m": 2.0, "b": -0.01})
    x2 = m.next_state(x, m.InputContainer({"u": 0.01}), 1.0)
    assert x2["w"] == pytest.approx(0.52) and x2["m"] == 2.0
    mu = m.output(x)["mu"]
    assert 0.3 < mu < 0.42 and m.event_state(x)["EOL"] == pytest.approx(0.5)
    assert not m.threshold_met(x)["EOL"] and m.threshold_met(m.StateContainer({"w": 1.0, "m": 1.0, "b": 0.0}))["EOL"]


def test_estimator_input_checks(tmp_path):
    with pytest.raises(RuntimeError, match="fit"):
        HealthEstimator().update(0.01, 0.35, False)
    p = dict(HealthEstimator.load().params_)
    for bad in ({**p, "sigma_mu": 0.0}, {k: v for k, v in p.items() if k != "lag"}, {**p, "c0": float("nan")}):
        (tmp_path / "p.json").write_text(json.dumps({"params": bad}))
        with pytest.raises(ValueError):
            HealthEstimator.load(tmp_path / "p.json")
    with pytest.raises(ValueError, match="flagged"):
        HealthEstimator().fit([{"rul_est": [1.0 - 0.003 * k for k in range(20)], "mu_b_est": [0.36] * 20,
                                "tested": [True] * 20}], [])  # fmt: skip


def test_prognostics_metrics():
    true = np.arange(100, 0, -1, dtype=float)
    m = prognostics_metrics(true * 1.1, true, 0)
    assert m["alpha_lambda"] == 1.0 and m["prognostic_horizon"] == 100.0
    pred = true.copy()
    pred[:50] *= 1.5  # wrong early, right from the true RUL 50 on
    m = prognostics_metrics(pred, true, 0)
    assert m["alpha_lambda"] == pytest.approx(0.5) and m["prognostic_horizon"] == 50.0
    assert prognostics_metrics(pred, true, 100)["alpha_lambda"] is None


@pytest.mark.slow
def test_shipped_calibration_is_reproduced():
    from train.fit.prognostics import main

    assert main(["--check"]) == 0
