"""Tests of the HUMS monitor: each pipeline step against hand-computable cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from monitor import (
    AnomalyDetector,
    DetectorParams,
    HUMSPipeline,
    NominalWearModel,
    ObserverParams,
    SensorTrace,
    TorqueObserver,
    VehicleConstants,
    design_gain,
    rul_from_gamma,
    window_size,
    z_critical,
    z_test_power,
)
from monitor.rul import archard_increment

# ---- a two-component toy GMM with a known conditional -------------------------------------
# component 0: c_e ~ 100 MJ +/- 50 MJ, mu_b 0.40 +/- 0.02, rho = +0.6
# component 1: c_e ~ 400 MJ +/- 50 MJ, mu_b 0.30 +/- 0.02, rho = -0.8
S_C, S_M = 50e6, 0.02


def toy_model() -> NominalWearModel:
    def cov(rho):
        return [[S_C**2, rho * S_C * S_M], [rho * S_C * S_M, S_M**2]]

    return NominalWearModel(
        np.array([0.5, 0.5]), np.array([[100e6, 0.40], [400e6, 0.30]]), np.array([cov(0.6), cov(-0.8)])
    )


def test_toy_conditional_matches_hand_computation():
    m = toy_model()
    # eq. 16: mean = mu_b + (s_mu / s_c) rho (c - m_c), var = (1 - rho^2) s_mu^2
    mean, sig = m.conditional(0, 150e6)
    assert mean == pytest.approx(0.40 + (0.02 / 50e6) * 0.6 * 50e6)  # 0.412
    assert sig == pytest.approx(np.sqrt(1 - 0.36) * 0.02)  # 0.016
    mean, sig = m.conditional(1, 350e6)
    assert mean == pytest.approx(0.30 + 0.8 * 0.02)  # 0.316
    assert sig == pytest.approx(0.6 * 0.02)  # 0.012
    np.testing.assert_allclose(m.conditional_sigmas(), [0.016, 0.012])
    with pytest.raises(ValueError):
        m.conditional(2, 0.0)


def test_component_log_likelihood_is_the_unweighted_gaussian():
    m = toy_model()
    x = np.array([[120e6, 0.41], [390e6, 0.29]])
    ll = m.component_log_likelihood(x[:, 0], x[:, 1])
    sc = np.array([1e6, 1.0])  # scipy's eigen-decomposition needs c_e in MJ; the Jacobian is 1e6
    for k in range(2):
        ref = stats.multivariate_normal(m.means[k] / sc, m.covariances[k] / np.outer(sc, sc)).logpdf(x / sc)
        np.testing.assert_allclose(ll[:, k], ref - np.log(1e6), rtol=1e-10)
    assert list(np.argmax(ll, axis=1)) == [0, 1]


def test_majority_vote_and_tie_break():
    det = AnomalyDetector.from_model(toy_model(), DetectorParams(window=3))
    assert det.vote(np.array([100e6, 110e6, 400e6]), np.array([0.40, 0.40, 0.30])) == 0
    assert det.vote(np.array([100e6, 400e6, 390e6]), np.array([0.40, 0.30, 0.30])) == 1
    det2 = AnomalyDetector.from_model(toy_model(), DetectorParams(window=2))
    # one vote each: A at component 0's mean, B near component 1. By hand (Mahalanobis squared):
    # A under component 1: (36 - 48 + 25) / 0.36 = 36.1; B under component 0: 92.6; B under 1: 2.0,
    # so the summed log-likelihood is far larger for component 1, which must win the tie
    # (a plain argmax of the vote counts would pick component 0)
    ce, mu = np.array([100e6, 330e6]), np.array([0.40, 0.32])
    assert list(np.argmax(toy_model().component_log_likelihood(ce, mu), axis=1)) == [0, 1]
    assert det2.vote(ce, mu) == 1
    assert det2.vote(ce[::-1], mu[::-1]) == 1


def test_z_test_statistic_and_sign_convention():
    det = AnomalyDetector.from_model(toy_model(), DetectorParams(window=3))
    assert det.window_ == 3
    pairs = [(140e6, 0.40), (150e6, 0.39), (160e6, 0.38)]
    for ce, mu in pairs[:2]:
        w = det.update(ce, mu)
        assert np.isnan(w.z) and not w.flag and w.component == -1  # window not full yet
    w = det.update(*pairs[2])
    # window mean c_e 150 MJ -> conditional N(0.412, 0.016^2); x_bar = 0.39
    z = (0.39 - 0.412) / (0.016 / np.sqrt(3))
    assert w.component == 0
    assert w.z == pytest.approx(z)
    assert w.z < 0  # below the nominal expectation: negative Z
    assert w.expected_mu_b == pytest.approx(0.412) and w.sigma == pytest.approx(0.016)
    assert not w.flag  # |Z| = 2.38 < 4.417
    # a friction loss far below the expectation is flagged, two-sided and "less"
    for alt in ("two-sided", "less"):
        d = AnomalyDetector.from_model(toy_model(), DetectorParams(window=3, alternative=alt))
        for ce in (140e6, 150e6, 160e6):
            w = d.update(ce, 0.35)
        assert w.z < -d.z_critical and w.flag
    # a friction *gain* is flagged only by the two-sided test
    res = {}
    for alt in ("two-sided", "less"):
        d = AnomalyDetector.from_model(toy_model(), DetectorParams(window=3, alternative=alt))
        for ce in (140e6, 150e6, 160e6):
            w = d.update(ce, 0.47)
        res[alt] = w.flag
        assert w.z > 4.5
    assert res == {"two-sided": True, "less": False}


def test_critical_values_and_power_analysis():
    assert z_critical(1e-5) == pytest.approx(4.4172, abs=1e-4)
    assert z_critical(1e-5, "less") == pytest.approx(4.2649, abs=1e-4)
    # hand computation: N >= ((z_{1-a/2} + z_{power}) sigma / d)^2 (the other tail is negligible)
    zsum = stats.norm.isf(0.5e-5) + stats.norm.isf(0.01)
    for sigma in (0.008, 0.0105, 0.012, 0.013, 0.02):
        assert window_size(sigma) == int(np.ceil((zsum * sigma / 0.051) ** 2))
    # the paper's N = 3 for power 0.99, distance 0.051, alpha 1e-5 holds for sigma in (0.01069, 0.01308]
    assert window_size(0.0107) == 3 and window_size(0.0130) == 3
    assert window_size(0.0106) == 2 and window_size(0.0131) == 4
    n = window_size(0.012)
    assert z_test_power(n, 0.012, 0.051, 1e-5) >= 0.99 > z_test_power(n - 1, 0.012, 0.051, 1e-5)
    with pytest.raises(ValueError):
        window_size(-1.0)
    with pytest.raises(ValueError):
        DetectorParams(alpha=2.0)
    with pytest.raises(ValueError):
        DetectorParams(alternative="greater")


def test_shipped_model_window_from_power_analysis():
    m = NominalWearModel.load()
    assert m.n_components == 4
    sig = float(np.max(m.conditional_sigmas()))
    det = AnomalyDetector.from_model(m)
    assert det.window_ == window_size(sig, 0.051, 1e-5, 0.99)
    # our calibration: largest conditional sigma ~0.01070, inside (0.01069, 0.01308], hence the paper's N = 3
    assert 0.01069 < sig <= 0.01308
    assert det.window_ == 3


def test_detector_fit_recovers_a_known_mixture():
    rng = np.random.default_rng(0)
    m = toy_model()
    x = np.concatenate([rng.multivariate_normal(m.means[k], m.covariances[k], 2000) for k in range(2)])
    det = AnomalyDetector().fit(x[:, 0], x[:, 1], n_components=2, seed=0)
    np.testing.assert_allclose(det.model_.means, m.means, rtol=0.02)
    np.testing.assert_allclose(det.model_.conditional_sigmas(), [0.016, 0.012], rtol=0.05)
    with pytest.raises(RuntimeError):
        AnomalyDetector().update(1.0, 0.3)
    with pytest.raises(ValueError):
        det.update(float("nan"), 0.3)


def test_model_file_roundtrip_and_corrupt(tmp_path):
    m = toy_model()
    p = tmp_path / "m.json"
    m.save(p)
    m2 = NominalWearModel.load(p)
    np.testing.assert_array_equal(m2.means, m.means)
    np.testing.assert_array_equal(m2.covariances, m.covariances)
    p.write_text("{not json")
    with pytest.raises(ValueError):
        NominalWearModel.load(p)
    p.write_text('{"format": "something else"}')
    with pytest.raises(ValueError):
        NominalWearModel.load(p)
    with pytest.raises(ValueError):
        NominalWearModel(np.array([1.0]), np.array([[0.0, 0.3]]), np.array([[[1.0, 2.0], [2.0, 1.0]]]))


# ---- RUL ------------------------------------------------------------------------------------
def test_archard_increment_and_rul_hand_case():
    n, dt = 101, 0.01
    p = np.full(n, 1.0e6)
    w = np.full(n, 100.0)
    # 1 s of 10 bar at 100 rad/s on R_eff 0.12 m: 1e6 * 100 * 0.12 * 1.0
    assert archard_increment(p, w, 0.12, dt) == pytest.approx(1.2e7)
    # trapezoid: linear ramp of P from 0 to 2e6 -> mean 1e6
    assert archard_increment(np.linspace(0, 2e6, n), w, 0.12, dt) == pytest.approx(1.2e7)
    assert rul_from_gamma(0.0, 10.0) == 1.0
    assert rul_from_gamma(2.5, 10.0) == pytest.approx(0.75)
    assert rul_from_gamma(12.0, 10.0) == 0.0
    with pytest.raises(ValueError):
        rul_from_gamma(1.0, 0.0)


# ---- observer -------------------------------------------------------------------------------
def test_gain_is_the_steady_state_kalman_gain():
    from scipy.linalg import solve_discrete_are

    from brake_env.params import CONFIGS, ModelParams

    veh = VehicleConstants.from_config(CONFIGS[0])
    dt, pr = 0.01, ObserverParams()
    L = design_gain(veh, dt, pr)
    r = veh.loaded_radius(0.0)
    A = np.array(
        [[1, 0, -dt / veh.mass, 0], [0, 1, dt * r / veh.inertia, -dt / veh.inertia], [0, 0, 1, 0], [0, 0, 0, 1]]
    )
    H = np.eye(2, 4)
    Q = np.diag([pr.sigma_speed**2, pr.sigma_wheel**2, pr.sigma_force**2, pr.sigma_torque**2])
    s = ModelParams().sensors
    R = np.diag([s.speed_noise**2, s.wheel_speed_noise**2])
    P = solve_discrete_are(A.T, H.T, Q, R)  # prior covariance
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    np.testing.assert_allclose(L, K, rtol=1e-5, atol=1e-12)


def _synthetic_trace(torque: float, force: float, n: int = 1000, dt: float = 0.01):
    """Noise-free signals of the observer's own model with constant F_x and T_b (no drag/thrust change)."""
    from brake_env.params import CONFIGS

    veh = VehicleConstants.from_config(CONFIGS[1])
    v = np.empty(n)
    w = np.empty(n)
    v[0], w[0] = 50.0, 50.0 / veh.loaded_radius(50.0)
    for k in range(1, n):
        vp = v[k - 1]
        thrust = veh.thrust0 * max(0.0, 1 - vp / veh.thrust_fade)
        v[k] = vp + dt * (-force - veh.drag * vp * vp + thrust) / veh.mass
        w[k] = w[k - 1] + dt * (veh.loaded_radius(vp) * force - torque) / veh.inertia
    return v, w, veh, CONFIGS[1]


def test_observer_recovers_a_constant_torque_and_energy():
    v, w, veh, cfg = _synthetic_trace(torque=1500.0, force=6000.0)
    mu = 0.35
    p = np.full(v.shape, 1500.0 / (veh.torque_gain * mu))
    est = TorqueObserver().estimate(v, w, p, 0.01, cfg)
    assert est.torque[-1] == pytest.approx(1500.0, rel=1e-3)
    assert est.force[-1] == pytest.approx(6000.0, rel=1e-3)
    # the torque is zero at the guess of touchdown: the transient is short
    assert abs(est.torque[300] - 1500.0) < 15.0
    assert est.mu_b_mean == pytest.approx(mu, abs=0.005)
    e_ref = np.sum(1500.0 * 0.5 * (w[1:] + w[:-1]) * 0.01)
    assert est.energy == pytest.approx(e_ref, rel=0.01)


def test_observer_pressure_guard():
    v, w, veh, cfg = _synthetic_trace(torque=1500.0, force=6000.0, n=400)
    p = np.full(v.shape, 1.0e5)  # 1 bar: below the 2 bar guard everywhere
    est = TorqueObserver().estimate(v, w, p, 0.01, cfg)
    assert np.isnan(est.mu_b_mean) and est.n_guarded == 0 and np.all(np.isnan(est.mu_b))
    with pytest.raises(ValueError):
        TorqueObserver().estimate(v, w, p[:-1], 0.01, cfg)
    with pytest.raises(ValueError):
        TorqueObserver().estimate(v, w * np.nan, p, 0.01, cfg)
    with pytest.raises(ValueError):
        ObserverParams(pressure_guard=0.0)


@pytest.mark.parametrize("scenario", ["heavy/dry_asphalt", "light/ice", "medium_a/snow"])
def test_observer_on_simulated_landings(scenario):
    from brake_env.params import get_scenario
    from train.reports.quality import landing_quality

    q = landing_quality(get_scenario(scenario), 0.3, 5)
    # spec targets 0.01 (mu_b) and 3 % (E_b); measured |mu_b err| <= 0.0020, |E_b err| <= 0.56 %
    assert abs(q["mu_b_err"]) <= 0.006
    assert abs(q["E_err_rel"]) <= 0.02


# ---- pipeline -------------------------------------------------------------------------------
def _landings(n: int, seed: int = 3, profile: str = "nominal"):
    from baselines.lifetime import iter_lifetime

    out = []
    for summ, res in iter_lifetime(profile, seed, record=True):
        out.append((summ, res))
        if len(out) == n:
            break
    return out


def test_pipeline_uses_only_the_measured_columns_and_works_offline(tmp_path):
    lands = _landings(4)
    a, b, c = HUMSPipeline(), HUMSPipeline(), HUMSPipeline()
    for i, (summ, res) in enumerate(lands):
        ra = a.process(res, summ["scenario"])
        garbage = res.trace.copy()
        garbage[:, 5:] = np.nan  # simulator truth destroyed (column 4: the current the BCU commanded)
        rb = b.process(garbage, summ["config"])
        path = tmp_path / f"landing{i}.csv"
        SensorTrace.from_array(res.trace).to_csv(path)
        rc = c.process(SensorTrace.from_csv(path), summ["config"])
        da, db = ra.to_dict(), rb.to_dict()
        assert da.keys() == db.keys()
        for k in da:
            assert da[k] == db[k] or (np.isnan(da[k]) and np.isnan(db[k])), k
        for k in ("rul", "energy", "mu_b", "c_e"):
            assert getattr(rc, k) == pytest.approx(getattr(ra, k), rel=1e-9)
    # the report after 4 landings: RUL from measured Archard close to the truth; window of N
    assert ra.landing == 4 and ra.window_n == a.detector.window_
    assert ra.rul == pytest.approx(lands[-1][0]["rul_true"], abs=1e-3)
    assert ra.c_e == pytest.approx(lands[-1][0]["cumulative_energy_J"], rel=0.03)
    assert np.isfinite(ra.z) and ra.component >= 0 and not ra.flag


def test_pipeline_rejects_bad_traces():
    p = HUMSPipeline()
    t = np.arange(10) * 0.01
    good = np.column_stack([t, np.full(10, 50.0), np.full(10, 190.0), np.full(10, 1e6)])
    with pytest.raises(ValueError):
        p.process(good[:, :3], "light")
    bad = good.copy()
    bad[3, 0] = bad[2, 0]  # non-uniform time
    with pytest.raises(ValueError):
        p.process(bad, "light")
    bad = good.copy()
    bad[5, 2] = np.inf
    with pytest.raises(ValueError):
        p.process(bad, "light")
    with pytest.raises(ValueError):
        p.process(good, "jumbo")
    with pytest.raises(ValueError):
        HUMSPipeline(gamma_f=-1.0)


# (the shipped GMM is what `brake fit characterize` produces: docs/monitor.md's reproduction block
# runs `brake fit characterize --check`, which exits non-zero otherwise; tests/test_docs.py runs it)


@pytest.mark.pin
def test_shipped_model_gives_the_papers_window_and_threshold():
    det = AnomalyDetector.from_model()
    # the largest conditional sigma of mu_b (documented 0.0107) gives N = 3 (paper 3.3)
    assert NominalWearModel.load().conditional_sigmas().max() == pytest.approx(0.01070, abs=2e-5)
    assert det.window_ == 3
    assert DetectorParams().alpha == 1e-5 and det.z_critical == pytest.approx(4.41717, abs=1e-5)


def test_sequential_detector_flags_a_slow_ramp_and_not_nominal_noise(tmp_path):
    """The CUSUM on the per-landing residual: white nominal noise is not flagged, a ramp the window
    Z-test misses at the same alpha is; its calibration reads back and bad files are refused."""
    import json

    from monitor import SequentialDetector, SequentialParams

    model = NominalWearModel.load()
    shipped = SequentialParams.load()
    from monitor.detector import cusum_threshold

    assert shipped.alpha == 1e-5 and abs(shipped.threshold - cusum_threshold(1e-5, shipped.drift)) < 1e-9
    p = SequentialParams(bias=0.0, sigma=0.01, drift=1.0, alpha=1e-5, threshold=shipped.threshold)
    seq = SequentialDetector(p, model)
    z = AnomalyDetector.from_model(model, DetectorParams(alpha=1e-5, window=3))
    rng = np.random.default_rng(1)
    c_e = np.linspace(1e6, 4e8, 300)
    noise = 0.01 * rng.standard_normal(300)
    flags = []
    for c, e in zip(c_e, noise, strict=True):
        flags.append(seq.update(c, model.expected_mu_b(c) + e).flag)
    assert not any(flags) and seq.statistic < p.threshold
    # a friction ramp of 0.3 sigma per landing from landing 101, noise-free: CUSUM flags, Z-test not yet
    seq.reset()
    z.reset()
    first_seq = first_z = None
    for k, c in enumerate(c_e[:120]):
        mu = model.expected_mu_b(c) - (0.003 * (k - 99) if k >= 100 else 0.0)
        if seq.update(c, mu).flag and first_seq is None:
            first_seq = k
        if z.update(c, mu).flag and first_z is None:
            first_z = k
    assert first_seq is not None and first_seq <= 108 and (first_z is None or first_z > first_seq)
    # the pipeline's default: the shipped calibration; another alpha another threshold
    assert HUMSPipeline(prognostics=None, sensor_validator=None).sequential.params == shipped
    strict = HUMSPipeline(prognostics=None, sensor_validator=None, detector_params=DetectorParams(alpha=1e-7))
    assert strict.sequential.params.threshold == pytest.approx(shipped.threshold + np.log(100.0) / 2.0)
    with pytest.raises(ValueError, match="sigma"):
        SequentialParams(bias=0.0, sigma=0.0)
    bad = tmp_path / "s.json"
    bad.write_text(json.dumps({"format": "aircraft-brake-gym/sequential-detector", "params": {"bias": 0.0}}))
    with pytest.raises(ValueError, match="params must hold"):
        SequentialParams.load(str(bad))
    with pytest.raises(ValueError, match="sequential must be"):
        HUMSPipeline(prognostics=None, sensor_validator=None, sequential="cusum")
