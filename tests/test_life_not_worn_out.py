"""A brake life that a fault keeps from wearing out (a reference-speed sensor reading 3x: the PID
barely brakes) ends at the safety stop as a life "not worn out": a result, never a traceback, and
never a life length that enters the Monte Carlo's mean life."""

from __future__ import annotations

import json

import pytest

import baselines.lifetime as bl

FAULT = "speed_gain:gain=3"


@pytest.fixture
def short_stop(monkeypatch):
    monkeypatch.setattr(bl, "MAX_LANDINGS", 12)  # (2000 in the kit: 46 s of HUMS landings)
    return 12


def _strip(r) -> str:
    return json.dumps({k: v for k, v in r.items() if k != "elapsed_s"}, sort_keys=True)  # (NaN as NaN)


def test_a_life_not_worn_out_stops_at_the_safety_stop_in_every_path(short_stop):
    from train.lives import run_lifetime_with_hums, run_lives_with_hums

    one = run_lifetime_with_hums("nominal", 3, faults=FAULT)
    assert one["worn_out"] is False and one["life_landings"] == short_stop
    assert len(one["sensor_fault_landings"]) == short_stop and one["false_alarms"] == 0
    ((_, lock),) = list(run_lives_with_hums([("nominal", 3, FAULT)], lanes=4))
    assert _strip(lock) == _strip(one)  # the lockstep life is the same life
    with pytest.raises(RuntimeError, match="not worn out"):
        bl.lifetime_length("nominal", 3, faults=FAULT)  # (a life length for calibration: worn out or an error)


def test_the_monte_carlo_keeps_a_life_not_worn_out_out_of_the_mean(short_stop):
    from train.lives import run_lifetime_with_hums
    from train.montecarlo import _mc_summary, profile_stats

    capped = _mc_summary("nominal", run_lifetime_with_hums("nominal", 3, faults=FAULT))
    assert capped["life_landings"] is None and capped["worn_out"] is False and capped["landings_flown"] == short_stop
    s = profile_stats([capped])
    assert s["life_n"] == 0 and s["life_mean"] is None and s["lives_not_worn_out"] == 1


def test_brake_life_one_reports_a_life_not_worn_out(short_stop, capsys, tmp_path):
    from train.cli.life import main

    assert main(["one", "--fault", FAULT, "--no-progress", "--json", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "brake not worn out after 12 landings" in out and "landings with a sensor fault 12" in out
    assert (tmp_path / "r.json").exists()
