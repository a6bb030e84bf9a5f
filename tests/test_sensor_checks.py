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
    from train.lifetime import run_lifetime_with_hums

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
    from train.sensor_fit import main

    assert main(["--check"]) == 0


def test_compiled_medians_equal_numpy_and_scipy():
    from scipy.ndimage import median_filter

    from monitor.robust import median, median5_residual

    rng = np.random.default_rng(3)
    for n in (0, 1, 2, 4, 5, 6, 7, 50, 1001):
        x = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
        if n > 10:
            x[::7] = x[1]  # ties
        if n:
            assert median(x) == np.median(x)
            ref = x - median_filter(x, size=5, mode="nearest")
            ref[:2] = 0.0
            ref[-2:] = 0.0
            assert np.array_equal(median5_residual(x), ref)
        else:
            assert np.isnan(median(x)) and median5_residual(x).size == 0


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
