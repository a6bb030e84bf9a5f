"""A spiking pressure sensor is a sensor fault, not a unit error: the pressure's unit checks judge the
bulk of the signal (monitor.trace_checks.OUTLIER_FRACTION), so a recorded landing with a few samples
to 500 bar is processed and reported as a pressure-sensor fault, while a trace in bar, psi or MPa is
still refused, and a clean landing's report is what it was."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import monitor.pipeline as pipeline_module
from brake_env.params import ModelParams
from monitor import HUMSPipeline
from monitor.pipeline import SensorTrace
from monitor.trace_checks import OUTLIER_FRACTION, format_problem, range_problems

BAR = 1e5


def _landing(seed: int = 0):
    from baselines.fastpath import simulate_landing
    from brake_env.landing import BrakeCampaign

    return simulate_landing(BrakeCampaign(), np.random.default_rng(seed), None, record=True)


@pytest.fixture(scope="module")
def landings():
    """Three recorded nominal PID landings: (trace with its commanded current, config name)."""
    out = []
    for seed in (0, 2, 5):
        res = _landing(seed)
        cols = (res.column(c) for c in ("t", "v_meas", "omega_meas", "p_meas"))
        out.append((SensorTrace(*cols, current=res.column("current")), res.summary["config"]))
    return out


def _with_pressure(tr: SensorTrace, p: np.ndarray) -> SensorTrace:
    return SensorTrace(tr.t, tr.v_meas, tr.omega_meas, p, current=tr.current)


def _spiked(tr: SensorTrace, n: int, value: float) -> SensorTrace:
    """``tr`` with ``n`` pressure samples, spread over the landing, reading ``value`` (Pa)."""
    p = tr.p_meas.copy()
    p[np.linspace(50, p.size - 50, n).astype(int)] = value
    return _with_pressure(tr, p)


def _same(a: dict, b: dict) -> bool:
    """Two report dicts equal bit for bit (NaN equal to NaN)."""
    return a.keys() == b.keys() and all(
        (isinstance(x, float) and isinstance(y, float) and (x.hex() == y.hex() or math.isnan(x) and math.isnan(y)))
        or x == y
        for x, y in ((a[k], b[k]) for k in a)
    )


def test_five_500_bar_samples_are_processed_and_flagged_as_a_pressure_sensor_fault(landings):
    tr, cfg = landings[0]
    spiky = _spiked(tr, 5, 500 * BAR)
    pipe = HUMSPipeline()
    rep = pipe.process(spiky, cfg)  # (raised "the pressure must be in Pa" before)
    assert rep.valid and rep.sensor_fault and rep.suspected == ("pressure",)
    assert not rep.tested and not rep.flag and rep.landing == 1 and pipe.landings == 1
    (reason,) = rep.sensor_reasons
    assert reason.startswith("pressure: p_meas reaches 5e+07 Pa") and f"5 of {tr.t.size} samples" in reason
    assert "must be in" not in reason  # (no blame on the units)
    nxt, cfg2 = landings[1]
    rep2 = pipe.process(nxt, cfg2)  # the monitor goes on: the next clean landing is processed normally
    assert rep2.valid and not rep2.sensor_fault and rep2.landing == 2


def test_the_spikes_are_a_pressure_finding_of_the_trace_checks(landings):
    tr, _ = landings[0]
    model = ModelParams()
    spiky = _spiked(tr, 5, 500 * BAR)
    args = (spiky.t, spiky.v_meas, spiky.omega_meas, spiky.p_meas, model)
    assert format_problem(*args) is None  # the units are right: the bulk of the signal is in Pa
    ((sensor, what),) = range_problems(*args)
    assert sensor == "pressure" and "5 of" in what
    assert range_problems(tr.t, tr.v_meas, tr.omega_meas, tr.p_meas, model) == []


@pytest.mark.parametrize(
    "share, value",
    [(0.01, 500 * BAR), (0.02, 500 * BAR), (0.02, -500 * BAR), (0.01, -50 * BAR)],
)
def test_up_to_a_few_percent_of_spikes_either_way_are_a_sensor_fault(landings, share, value):
    for tr, cfg in landings:
        n = max(1, int(share * tr.t.size))
        rep = HUMSPipeline().process(_spiked(tr, n, value), cfg)
        assert rep.valid and rep.sensor_fault and rep.suspected == ("pressure",), rep.sensor_reasons
        assert f"{n} of {tr.t.size} samples" in rep.sensor_reasons[0]


def test_spikes_without_the_commanded_current_or_sensor_validation_are_flagged_too(landings):
    tr, cfg = landings[0]
    spiky = _spiked(tr, 5, 500 * BAR)
    array = np.column_stack([spiky.t, spiky.v_meas, spiky.omega_meas, spiky.p_meas])  # (no current column)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rep = HUMSPipeline().process(array, cfg)
    assert rep.valid and rep.sensor_fault and rep.suspected == ("pressure",)
    rep = HUMSPipeline(sensor_validator=None).process(spiky, cfg)  # (the paper's pipeline)
    assert rep.valid and rep.sensor_fault and rep.suspected == ("pressure",)


@pytest.mark.parametrize(
    "unit, scale, message",
    [
        ("bar", 1 / BAR, "must be in Pa"),
        ("psi", 1 / 6894.76, "must be in Pa"),
        ("MPa", 1e-6, "must be in Pa"),
        ("kPa", 1e-3, "must be in Pa"),
        ("Pa x 10", 10.0, "must be in Pa"),
        ("sign flipped", -1.0, "sign flipped"),
    ],
)
def test_a_trace_in_another_unit_is_still_refused(landings, unit, scale, message):
    tr, cfg = landings[0]
    pipe = HUMSPipeline()
    with pytest.raises(ValueError, match=message):
        pipe.process(_with_pressure(tr, tr.p_meas * scale), cfg)
    assert pipe.landings == 0 and pipe.gamma == 0.0 and pipe.c_e == 0.0
    rep = HUMSPipeline(on_invalid="skip").process(_with_pressure(tr, tr.p_meas * scale), cfg)
    assert not rep.valid and message in rep.invalid_reason and not rep.sensor_fault


def test_a_trace_in_bar_with_spikes_is_still_a_unit_error(landings):
    tr, cfg = landings[0]
    in_bar = _with_pressure(tr, tr.p_meas / BAR)
    with pytest.raises(ValueError, match="must be in Pa"):
        HUMSPipeline().process(_spiked(in_bar, 5, 500.0), cfg)  # (500 "bar" spikes)
    with pytest.raises(ValueError, match="must be in Pa"):
        HUMSPipeline().process(_spiked(in_bar, 5, 500 * BAR), cfg)  # (spikes beyond the floor)


def test_more_spikes_than_the_outlier_fraction_are_refused(landings):
    """Past OUTLIER_FRACTION of the samples, out-of-range readings are the bulk of the signal."""
    tr, cfg = landings[0]
    n = int(2 * OUTLIER_FRACTION * tr.t.size)
    with pytest.raises(ValueError, match="must be in Pa"):
        HUMSPipeline().process(_spiked(tr, n, 500 * BAR), cfg)


def test_a_clean_landing_gives_the_report_it_gave_before(landings, monkeypatch):
    """No new flag on a clean landing: each report is bit for bit the one of the code path before
    (a recorded trace's range was not checked: range_problems not called)."""
    model = ModelParams()
    now = HUMSPipeline()
    reports = []
    for k, (tr, cfg) in enumerate(landings, start=1):
        assert format_problem(tr.t, tr.v_meas, tr.omega_meas, tr.p_meas, model) is None
        rep = now.process(tr, cfg, landing=k)
        assert rep.valid and not rep.sensor_fault and rep.suspected == () and rep.sensor_reasons == ()
        reports.append(rep.to_dict())
    monkeypatch.setattr(pipeline_module, "range_problems", lambda *a: [])
    before = HUMSPipeline()
    for k, (tr, cfg) in enumerate(landings, start=1):
        assert _same(before.process(tr, cfg, landing=k).to_dict(), reports[k - 1])


def test_a_simulated_spiking_pressure_sensor_is_still_flagged():
    """The kit's own BCU (the fast path's LandingResult): out of range samples stay a sensor fault."""
    from baselines.fastpath import simulate_landing
    from brake_env.faults import parse_faults
    from brake_env.landing import BrakeCampaign

    camp = BrakeCampaign(faults=parse_faults("pressure_spikes:amplitude=3e7"))
    res = simulate_landing(camp, np.random.default_rng(0), None, record=True)
    rep = HUMSPipeline().process(res, res.summary["config"])
    assert rep.valid and rep.sensor_fault and rep.suspected[0] == "pressure"
