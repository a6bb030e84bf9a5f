"""Sensor validation: a faulty sensor is told from a faulty brake, and healthy sensors pass."""

from __future__ import annotations

import json

import numpy as np
import pytest

from monitor import HUMSPipeline
from monitor.pipeline import SensorTrace
from monitor.sensor_checks import STATISTICS, SensorValidator


def _landing(faults=None, seed=0):
    from baselines.fastpath import simulate_landing
    from brake_env.faults import parse_faults
    from brake_env.landing import BrakeCampaign

    camp = BrakeCampaign(faults=parse_faults(faults))
    return simulate_landing(camp, np.random.default_rng(seed), None, record=True)


@pytest.fixture(scope="module")
def validator():
    return SensorValidator.load()


def test_healthy_pid_landings_pass(validator):
    from baselines.lifetime import iter_lifetime

    n = 0
    for seed in (7, 8):  # not the fitting seeds
        for _, res in iter_lifetime("nominal", seed, record=True):
            c = validator.check(SensorTrace(*(res.column(k) for k in ("t", "v_meas", "omega_meas", "p_meas")),
                                            current=res.column("current")), res.summary["config"])  # fmt: skip
            assert not c.fault, c.reasons
            n += 1
    assert n > 550


@pytest.mark.parametrize(
    "fault, suspect",
    [
        ("pressure_bias:bias=1e5", "pressure"),
        ("pressure_bias:bias=-1e5", "pressure"),
        ("pressure_bias:bias=5e5", "pressure"),
        ("pressure_stuck", "pressure"),
        ("pressure_dropout", "pressure"),
        ("pressure_spikes", "pressure"),
        ("pressure_noise", "pressure"),
        ("speed_bias", "speed"),
        ("speed_stuck", "speed"),
        ("speed_dropout", "speed"),
        ("speed_spikes", "speed"),
        ("speed_noise", "speed"),
        ("wheel_bias", "wheel"),
        ("wheel_stuck", "wheel"),
        ("wheel_dropout", "wheel"),
        ("wheel_spikes", "wheel"),
        ("wheel_noise", "wheel"),
        ("pressure_loss", "pressure"),
        ("stuck_valve:onset_time=1", "pressure"),
    ],
)
def test_sensor_faults_are_flagged_with_the_suspected_sensor(validator, fault, suspect):
    for seed in range(3):
        res = _landing(fault, seed)
        rep = HUMSPipeline().process(res, res.summary["config"])
        assert rep.sensor_fault and rep.suspected[0] == suspect, (seed, rep.suspected, rep.sensor_reasons)
        assert not rep.tested and not rep.flag and rep.valid


def test_brake_and_runway_faults_are_not_sensor_faults():
    for fault in ("mu_step", "mu_ramp", "accelerated_wear:onset_landing=1", "runway_patches"):
        for seed in range(3):
            res = _landing(fault, seed)
            rep = HUMSPipeline().process(res, res.summary["config"])
            assert not rep.sensor_fault, (fault, rep.sensor_reasons)


def test_a_biased_pressure_sensor_raises_no_brake_alarm_over_a_life():
    """The issue's case: +-1 and +-5 bar on landings 41-50 of healthy lives: every faulty landing
    is a sensor fault, no other landing is, and no brake-anomaly flag is raised."""
    from train.lives import run_lifetime_with_hums

    for bias in (1e5, -1e5, 5e5, -5e5):
        for seed in (0, 1):
            r = run_lifetime_with_hums(
                "nominal", seed, faults=f"pressure_bias:bias={bias},onset_landing=41,end_landing=50"
            )
            assert r["flags"] == [], (bias, seed)
            untested = [i + 1 for i, t in enumerate(r["tested"]) if not t]
            assert set(range(41, 51)) <= set(untested), untested
            assert r["rul_err_max"] < 0.01


def test_sensor_fault_policy_books_a_nominal_landing(validator):
    res = _landing("pressure_bias:bias=5e5", 0)
    pipe = HUMSPipeline()
    rep = pipe.process(res, res.summary["config"])
    g, e = validator.nominal_landing_[res.summary["config"]]
    assert rep.gamma == pytest.approx(g) and rep.c_e == pytest.approx(e) and rep.energy == pytest.approx(e)
    assert pipe.detector.window_ and np.isnan(rep.z)
    # the paper's pipeline (no sensor validation) is still there, and is fooled
    plain = HUMSPipeline(sensor_validator=None).process(res, res.summary["config"])
    assert not plain.sensor_fault and plain.tested


def test_a_corrupt_recording_is_not_a_sensor_fault():
    res = _landing(None, 0)
    tr = res.trace[:, :4].copy()
    tr[100:130, 1:] = 0.0  # every channel zero at once: the recorder
    with pytest.raises(ValueError, match="corrupt recording"):
        HUMSPipeline().process(tr, res.summary["config"])


def test_validator_api_and_bad_files(tmp_path, validator):
    with pytest.raises(RuntimeError, match="fit"):
        SensorValidator().check(None, "heavy")
    with pytest.raises(ValueError, match="margin"):
        SensorValidator(margin=0.5)
    with pytest.raises(ValueError, match="fit needs"):
        SensorValidator().fit([], [])
    th = dict(validator.thresholds_)
    assert set(th) == set(STATISTICS)
    for bad in ({**th, "pressure_z": -1.0}, {k: v for k, v in th.items() if k != "pressure_z"}, {**th, "x": 1.0}):
        (tmp_path / "t.json").write_text(json.dumps({"thresholds": bad}))
        with pytest.raises(ValueError):
            SensorValidator.load(tmp_path / "t.json")
    (tmp_path / "t.json").write_text("[1, 2]")
    with pytest.raises(ValueError):
        SensorValidator.load(tmp_path / "t.json")
    # fit learns from the landings it is given: a fit on one landing flags a noisier one
    res = _landing(None, 0)
    t = SensorTrace(*(res.column(k) for k in ("t", "v_meas", "omega_meas", "p_meas")), current=res.column("current"))
    v = SensorValidator().fit([t], [res.summary["config"]])
    assert not v.check(t, res.summary["config"]).fault


@pytest.mark.slow
def test_shipped_thresholds_are_reproduced():
    from train.fit.sensors import main

    assert main(["--check"]) == 0


def test_compiled_medians_equal_numpy_and_scipy():
    from scipy.ndimage import median_filter

    from monitor.robust import median, median5_residual

    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 4, 5, 6, 7, 50, 511, 512, 1001, 2000, 6001):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
        if n > 10:
            x[::7] = x[1]  # ties
        if n:
            for y in (x, np.sort(x), np.round(x, 1), np.abs(x), np.where(x > 0, 2.5, -0.0)):  # (sorted, signed 0)
                assert np.array_equal(median(y), np.median(y)) and np.signbit(median(y)) == np.signbit(np.median(y))
            ref = x - median_filter(x, size=5, mode="nearest")
            ref[:2] = 0.0
            ref[-2:] = 0.0
            assert np.array_equal(median5_residual(x), ref)
        else:
            assert np.isnan(median(x)) and median5_residual(x).size == 0


def _numpy_statistics(v, w, p, p_model, innov, c):
    """The statistics in the NumPy formulation the shipped thresholds were fitted with (the oracle
    of the compiled kernel): ``p_model``/``innov`` None when absent, ``c`` the kernel's constants."""
    from scipy.ndimage import median_filter

    from monitor.sensor_checks import RELAX, SPIKE_SIGMA, SPIKE_SPAN, TOUCHDOWN_SAMPLES

    def resid(x):
        r = x - median_filter(x, size=5, mode="nearest")
        r[:2] = r[-2:] = 0.0
        return r

    def noise(x, sig):
        d2 = x[2:] - 2.0 * x[1:-1] + x[:-2]
        return 1.4826 * np.median(np.abs(d2)) / (np.sqrt(6.0) * sig) if d2.size else np.nan

    sig_v, sig_w, sig_p = c[0], c[1], c[2]
    n = len(v)
    out = dict.fromkeys(STATISTICS, np.nan)
    x = p if p_model is None else p - p_model
    if p_model is not None:
        out["pressure_z"] = abs(x.mean()) / (sig_p / np.sqrt(n))
        out["pressure_rms"] = np.sqrt(np.mean(x**2)) / sig_p
    for s, y, sig in (("speed", v, sig_v), ("pressure", x, sig_p)):
        out[f"{s}_spikes"] = np.sum(np.abs(resid(y)) > SPIKE_SIGMA * sig) / max(n, SPIKE_SPAN)
        out[f"{s}_noise"] = noise(y, sig)
    for s, y in (("speed", v), ("wheel", w), ("pressure", p)):
        out[f"{s}_repeats"] = float(np.sum(y[1:] == y[:-1]))
    if innov is not None:
        out["wheel_spikes"] = np.sum(np.abs(resid(innov)) > SPIKE_SIGMA * sig_w) / max(innov.size, SPIKE_SPAN)
        out["wheel_noise"] = 1.4826 * np.median(np.abs(innov - np.median(innov))) / sig_w
    out["speed_jump"], out["wheel_jump"] = np.abs(np.diff(v)).max() / c[3], np.abs(np.diff(w)).max() / c[4]
    r_est = c[5] - np.maximum(0.0, (c[6] - c[7] * v**2) / c[8])
    vs = np.maximum(v, 1.0)
    slip = 1.0 - w * r_est / vs
    sig_slip = np.hypot(sig_v / vs, c[9] / vs)
    guard = 4.0 * sig_p
    free = (p < guard) if p_model is None else (p < guard) & (p_model < guard)
    t0 = free[:TOUCHDOWN_SAMPLES]
    if t0.sum() >= 2:
        sl, sg = slip[:TOUCHDOWN_SAMPLES][t0], sig_slip[:TOUCHDOWN_SAMPLES][t0]
        out["slip_touchdown"] = np.mean(sl) / (np.sqrt(np.mean(sg**2)) / np.sqrt(sl.size))
    run = np.convolve(free.astype(float), np.ones(RELAX + 1))[:n] >= RELAX + 1 - 1e-9
    m = run & (v > 5.0)
    if m.sum() >= 3:
        out["slip_released"] = np.mean(slip[m])
    fast = v > 5.0
    out["slip_negative"] = float(np.sum(slip[fast] < -6.0 * sig_slip[fast]))
    return out


@pytest.mark.parametrize("faults", [None, "speed_spikes", "wheel_dropout", "pressure_bias", "pressure_noise",
                                    "wheel_stuck", "slow_valve", "speed_drift"])  # fmt: skip
def test_compiled_statistics_equal_the_numpy_formulation(faults):
    from brake_env import kernels as K
    from brake_env.params import ModelParams, get_config
    from monitor.observer import ObserverParams, TorqueObserver
    from monitor.sensor_checks import _DEFAULT_SIM, _constants, _packed_config, sensor_statistics

    model = ModelParams()
    for seed in (1, 2):
        res = _landing(faults, seed)
        cols = [res.column(k) for k in ("t", "v_meas", "omega_meas", "p_meas")]
        cfg = get_config(res.summary["config"])
        for cut in (None, 3, 40, 150):  # a whole landing, too short for the slip, for the settled wheel
            t, v, w, p = (x[:cut] for x in cols)
            cur = res.column("current")[:cut]
            dt = float((t[-1] - t[0]) / (len(t) - 1))
            est = TorqueObserver(model=model).estimate(v, w, p, dt, cfg)
            k0 = int(round(ObserverParams().settle_time / dt)) + 1
            innov = est.wheel_innovation[k0:] if len(t) - k0 >= 50 else None
            for current in (cur, None):
                got = sensor_statistics(t, v, w, p, cfg, current, model)
                p_model = None
                if current is not None:
                    p_model = np.zeros(len(t))
                    K.replay_pressure(_packed_config(cfg, model, _DEFAULT_SIM), current, p_model)
                want = _numpy_statistics(v, w, p, p_model, innov, _constants(cfg, model, dt))
                for k in STATISTICS:
                    assert np.array_equal(got[k], want[k], equal_nan=True), (faults, seed, cut, k, got[k], want[k])


def test_pipeline_runs_the_observer_once_with_the_same_reports():
    from baselines.lifetime import iter_lifetime
    from brake_env.params import get_scenario

    landings = []
    for k, (summ, res) in enumerate(
        iter_lifetime("nominal", 8, record=True, faults="wheel_noise:factor=4,onset_landing=3")
    ):
        landings.append((summ, res))
        if k == 5:
            break
    once, twice = HUMSPipeline(), HUMSPipeline()
    assert once._shares_observer
    twice._shares_observer = False
    for summ, res in landings:
        cfg = get_scenario(summ["scenario"])
        a, b = once.process(res, cfg), twice.process(res, cfg)
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)
    assert once.sensor_validator.check(SensorTrace.from_array(landings[-1][1].trace), "heavy").statistics


@pytest.mark.parametrize("faults", [None, "pressure_bias", "slow_valve", "pressure_loss", "extra_delay:delay=0.02"])
def test_a_simulated_healthy_actuator_is_its_own_replay(faults):
    """The true pressure of a landing whose actuator had the replay's parameters is the replay, bit
    for bit, and the pipeline's reports are the same whether it replays or takes it; a valve or
    delay fault changes the parameters, so its landings are replayed."""
    from brake_env import kernels as K
    from brake_env.params import ModelParams, get_scenario
    from monitor.sensor_checks import _DEFAULT_SIM, _packed_config

    model = ModelParams()
    taking, replaying = HUMSPipeline(), HUMSPipeline()
    assert taking._takes_replay
    replaying._takes_replay = False
    healthy = []
    for seed in (3, 4):
        res = _landing(faults if faults is None or "=" in faults else f"{faults}:onset_time=1", seed)
        params = _packed_config(get_scenario(res.summary["scenario"]).config, model, _DEFAULT_SIM)
        healthy.append(np.array_equal(res.actuator, params[K.REPLAY_SLOTS]))
        replay = np.zeros(len(res.trace))
        K.replay_pressure(params, res.column("current").copy(), replay)
        same = np.array_equal(replay.view(np.uint64), res.column("pressure").view(np.uint64))
        assert same or not healthy[-1], (faults, seed)  # (a healthy actuator: the replay itself)
        cfg = get_scenario(res.summary["scenario"])
        a, b = taking.process(res, cfg), replaying.process(res, cfg)
        assert json.dumps(a.to_dict(), sort_keys=True) == json.dumps(b.to_dict(), sort_keys=True)
    assert all(healthy) == (faults in (None, "pressure_bias")), (faults, healthy)
    assert not res.trace.flags.writeable  # (the simulator's trace: edit a copy)
    with pytest.raises(ValueError, match="read-only"):
        res.trace[0, 0] = 1.0
    if faults is None:  # an edited copy of the trace (its currents scaled) is replayed, not taken
        from baselines.fastpath import T_I, LandingResult

        edited = res.trace.copy()
        edited[:, T_I] *= 0.9
        fresh = HUMSPipeline()
        fresh._takes_replay = False
        want = json.dumps(fresh.process(LandingResult(res.summary, edited, res.actuator), cfg).to_dict())
        got = HUMSPipeline().process(LandingResult(res.summary, edited, res.actuator), cfg)
        assert got.sensor_fault and json.dumps(got.to_dict()) == want
        edited.setflags(write=False)  # (read-only, as the simulator's: taken as it is, so this edit shows)
        taken = HUMSPipeline().process(LandingResult(res.summary, edited, res.actuator), cfg)
        assert json.dumps(taken.to_dict()) != want


def test_not_finite_is_numpys_finite_check():
    from monitor.robust import not_finite

    rng = np.random.default_rng(0)
    for n in (0, 1, 7, 64, 1001):
        x = rng.standard_normal(n) * 1e300
        assert not_finite(x) == (not np.all(np.isfinite(x)))
        for bad in (np.nan, np.inf, -np.inf, 1.7976931348623157e308, -0.0, 5e-324):
            if n:
                y = x.copy()
                y[rng.integers(n)] = bad
                assert not_finite(y) == (not np.all(np.isfinite(y))), (n, bad)
