"""The health-state estimator (ProgPy model + UKF): Archard's RUL on a healthy brake, the true
wear on the paper's faulty brake, with an interval that covers it; prognostics metrics."""

from __future__ import annotations

import functools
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
    doc = json.loads(json.dumps(HealthEstimator.load().to_dict()))
    for bad in ({"z": -1.0, "stats": {}}, {"z": 5.0, "stats": {"heavy/ice": [0.05, 0.0]}}, {"stats": {}}):
        (tmp_path / "p.json").write_text(json.dumps({**doc, "runway": bad}))
        with pytest.raises(ValueError, match="runway"):
            HealthEstimator.load(tmp_path / "p.json")
    old = {k: v for k, v in doc["params"].items() if k not in ("wear_drop", "wear_drop_max", "archard_std")}
    (tmp_path / "p.json").write_text(json.dumps({"params": old}))  # a calibration of before issue 24
    with pytest.raises(ValueError, match="archard_std"):
        HealthEstimator.load(tmp_path / "p.json")
    with pytest.raises(ValueError, match="flagged"):
        HealthEstimator().fit([{"rul_est": [1.0 - 0.003 * k for k in range(20)], "mu_b_est": [0.36] * 20,
                                "tested": [True] * 20}], [])  # fmt: skip


def test_prognostics_metrics_are_progpys():
    # a life of 100 landings: at landing t the true RUL is 100 - t
    true = 100.0 - np.arange(1, 101, dtype=float)
    m = prognostics_metrics(true * 1.1, true * 1.1, true * 1.1, 0)
    assert m["alpha_lambda"] == 1.0 and m["prognostic_horizon"] == 99.0
    assert m["relative_accuracy"] == pytest.approx(0.9)
    pred = true.copy()
    pred[:50] *= 1.5  # wrong early, right from landing 51 on
    m = prognostics_metrics(pred, pred * 0.9, pred * 1.1, 0)
    assert m["alpha_lambda"] == pytest.approx(49 / 99) and m["prognostic_horizon"] == 49.0  # landings 51-99
    assert prognostics_metrics(pred, pred, pred, 100) == {
        "alpha_lambda": None, "prognostic_horizon": None, "relative_accuracy": None
    }  # fmt: skip
    # a wide interval: less than beta = 0.5 of it within +-20 % of the truth
    assert prognostics_metrics(true, true * 0.0, true * 3.0, 0)["alpha_lambda"] == 0.0


# ---- the hypothesis bank (monitor.hypotheses) on synthetic residuals: no physics ------------
ONSET, FLAG, LIFE = 51, 53, 120


def _residuals(kind: str, seed: int = 0) -> np.ndarray:
    """The friction residual of landings 1..LIFE of a synthetic fault from landing ONSET (noise:
    the calibration's sigma_mu)."""
    rng = np.random.default_rng(seed)
    n = np.arange(1, LIFE + 1) - ONSET + 1  # landings since the onset (1 at the onset)
    r = {
        "nominal": np.zeros(LIFE),
        "friction_step": np.where(n >= 1, -0.06, 0.0),
        "friction_ramp": np.where(n >= 1, -0.004 * n, 0.0),
        "friction_intermittent": np.where((n >= 1) & (np.arange(LIFE) % 3 == 0), -0.1, 0.0),
        "wear": np.where(n >= 1, -np.minimum(0.012 * n, 0.06), 0.0),
    }[kind]
    return r + 0.0105 * rng.standard_normal(LIFE)


@functools.cache
def _fly(kind: str, seed: int = 1):
    """A HealthEstimator fed the synthetic residuals at the healthy mean increment, flagged from
    FLAG; under ``wear`` the true wear runs at the fleet's multiplier from the onset, and the
    friction follows the law at it."""
    est = HealthEstimator.load()
    p = est.params_
    states, w, true = [], 0.0, 0.0
    for k, r in enumerate(_residuals(kind, seed), start=1):
        w += p["u_bar"]
        true += p["u_bar"] * (p["m_prior"] if kind == "wear" and k >= ONSET else 1.0)
        mu = est._law(true) + r
        states.append(est.update(p["u_bar"], mu, k >= FLAG))
    return est, states, 1.0 - true


@pytest.mark.parametrize("kind", ["friction_step", "friction_ramp", "friction_intermittent", "wear", "nominal"])
def test_the_bank_names_the_hypothesis(kind):
    _, states, _ = _fly(kind)
    states = list(states)
    assert all(s.hypothesis == "nominal" and s.hypothesis_prob == 1.0 for s in states[: FLAG - 1])
    last = states[-1]
    assert last.hypothesis == kind and last.hypothesis_prob > 0.5, (last.hypothesis, last.hypothesis_prob)


@pytest.mark.parametrize("kind", ["friction_step", "friction_ramp", "friction_intermittent"])
def test_friction_faults_do_not_move_the_wear_estimate(kind):
    est, states, true = _fly(kind)
    assert true == pytest.approx(1.0 - est.wa)  # (a friction fault wears at the healthy rate)
    for k, s in enumerate(states[FLAG + 9 :], start=FLAG + 10):  # from 10 after the flag: Archard's RUL
        assert abs(s.rul - (1.0 - k * est.params_["u_bar"])) < 0.03 and s.rul_low <= s.rul_high
    assert states[-1].p_wear < 0.05 and states[-1].wear_rate == pytest.approx(1.0, abs=0.06)
    assert states[-1].rul == pytest.approx(true, abs=2e-3) and states[-1].rul_low <= true <= states[-1].rul_high


def test_accelerated_wear_moves_it():
    est, states, true = _fly("wear")
    assert states[-1].p_wear > 0.9 and states[-1].wear_rate > 1.8
    assert states[-1].rul < 1.0 - est.wa - 0.05  # faster than Archard's wear
    assert abs(states[-1].rul - true) < 0.05 and states[-1].rul_low <= true <= states[-1].rul_high


@pytest.mark.slow
def test_shipped_calibration_is_reproduced():
    from train.fit.prognostics import main

    assert main(["--check"]) == 0


def test_onsets_are_first_faulty_landings():
    """One convention, 1-based landings: a record's onset_landing is the fault's first faulty landing
    (issue 24: --fault ...,onset_landing=31 was summarised as 30), the paper's profile's is 51, and
    the delay counts from it (0: flagged on the onset landing)."""
    from train.lifetime_record import fault_onset, lifetime_metrics
    from train.montecarlo import _mc_summary

    assert fault_onset("nominal", "mu_step:onset_landing=31") == 31
    assert fault_onset("nominal", "pressure_bias:onset_landing=41,end_landing=50+mu_step:onset_landing=45") == 41
    assert fault_onset("faulty", None) == 51 and fault_onset("nominal", None) is None
    n = 40
    rec = {"onset_landing": 31, "life_landings": n, "rul_true": [1.0] * n, "rul_est": [1.0] * n,
           "mu_b_true": [0.4] * n, "mu_b_est": [0.4] * n, "z": [0.0] * n, "tested": [True] * n}  # fmt: skip
    for flags, false_alarms, delay in (([31, 32], 0, 0), ([30, 33], 1, None), ([34], 0, 3)):
        m = lifetime_metrics({**rec, "flags": flags, "first_flag": flags[0]})
        assert (m["false_alarms"], m["detection_delay"]) == (false_alarms, delay)
    assert _mc_summary("fault", {**rec, "flags": [], "first_flag": None})["onset_landing"] == 31


def test_runway_patches_raise_no_brake_flag():
    """Ice under the landing is in the tire-runway friction estimate, not in mu_b: the patch
    landings are reported as ``runway`` and not tested (seed 39 raised brake flags on landings 50
    and 51 before the runway check)."""
    from train.fault_study import fault_spec
    from train.lives import run_lifetime_with_hums

    r = run_lifetime_with_hums("nominal", 39, faults=fault_spec("runway_patches"), max_landings=52)
    assert r["flags"] == []
    runway = [k + 1 for k, h in enumerate(r["hypothesis"]) if h == "runway"]
    assert set(runway) <= set(range(41, 51)) and len(runway) >= 8
    assert not any(r["tested"][k - 1] for k in runway) and all(np.isfinite(r["mu_x"][k - 1]) for k in runway)


def test_the_filter_is_progpys_ukf_bit_for_bit():
    """The estimator's UKF moves its sigma points through the model's arithmetic on arrays; ProgPy's
    own UKF (containers around every point) gives the very same estimates."""
    import warnings

    from progpy.state_estimators import UnscentedKalmanFilter
    from progpy.uncertain_data import MultivariateNormalDist

    from monitor.prognostics import _progpy

    est = HealthEstimator.load()
    p = est.params_
    rng = np.random.default_rng(3)
    model = brake_wear_model(p)
    filters = []
    for cls in (_progpy()[1], UnscentedKalmanFilter):
        x0 = MultivariateNormalDist(["w", "m", "b"], np.array([0.4, 1.8, -0.01]), np.diag([1e-4, 0.09, 1e-4]))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            f = cls(model, x0, t0=0.0, dt=1.0, Q=np.diag([1e-8, 1e-6, 1e-6]))
        f.filter.R = np.array([[p["sigma_mu"] ** 2]])
        filters.append(f)
    for t in range(1, 40):
        u, mu = 0.0033 * (1 + 0.2 * rng.standard_normal()), 0.35 + 0.02 * rng.standard_normal()
        for f in filters:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                f.estimate(float(t), {"u": u}, {"mu": mu})
        a, b = (f.filter for f in filters)
        assert np.array_equal(a.x.view(np.uint64), b.x.view(np.uint64)), t
        assert np.array_equal(a.P.view(np.uint64), b.P.view(np.uint64)), t


def test_the_compiled_mixture_quantile_is_the_bisection():
    import math

    from monitor.prognostics import _mixture_quantile

    def reference(comps, q):  # (the Python bisection it replaced)
        comps = [c for c in comps if c[0] > 0]
        lo = min(m - 10 * s for _, m, s in comps)
        hi = max(m + 10 * s for _, m, s in comps)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if sum(w * 0.5 * math.erfc((m - mid) / (s * math.sqrt(2.0))) for w, m, s in comps) < q:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    rng = np.random.default_rng(0)
    for _ in range(300):
        pw = float(rng.choice([0.0, 1.0, rng.uniform()]))
        comps = [
            (pw, rng.uniform(-0.2, 1.0), rng.uniform(1e-9, 0.3)),
            (1.0 - pw, rng.uniform(0, 1), rng.uniform(1e-9, 0.2)),
        ]
        for q in (0.05, 0.5, 0.95):
            assert _mixture_quantile(comps, q) == reference(comps, q)
    with pytest.raises(ValueError, match="positive weight"):
        _mixture_quantile([(0.0, 0.5, 0.1)], 0.5)
