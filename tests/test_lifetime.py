"""brake-lifetime: the paper's run-to-failure targets with the default seed, the CLI outputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from life_cli import life_main as main

from train.cli.life import DEFAULT_SEED
from train.lives import run_lifetime_with_hums
from train.montecarlo import markdown_table, monte_carlo


@pytest.fixture(scope="module")
def nominal():
    return run_lifetime_with_hums("nominal", DEFAULT_SEED)


@pytest.fixture(scope="module")
def faulty():
    return run_lifetime_with_hums("faulty", DEFAULT_SEED)


def test_nominal_default_seed_meets_paper_targets(nominal):
    r = nominal
    assert abs(r["life_landings"] - 303) <= 15
    assert r["flags"] == [] and r["first_flag"] is None and r["onset_landing"] is None
    n = r["life_landings"]
    for k in ("rul_true", "rul_est", "z", "mu_b_true", "mu_b_est", "c_e_est"):
        assert len(r[k]) == n
    # Archard on measured signals tracks the true wear of a healthy brake (measured 2.7e-5)
    assert r["rul_err_max"] < 1e-4
    # the observer's mean mu_b of the tested landings (measured max 0.0083, RMS 0.0016; spec 0.01)
    assert r["mu_b_err_max"] < 0.01 and r["mu_b_err_rms"] < 0.004


def test_faulty_default_seed_meets_paper_targets(faulty):
    r = faulty
    assert abs(r["life_landings"] - 154) <= 15
    assert r["onset_landing"] == 51  # the first faulty landing (1-based)
    assert r["first_flag"] is not None and 51 <= r["first_flag"] <= 57
    assert all(f > 50 for f in r["flags"])
    assert r["missed_after_first_flag"] == 0
    assert r["flags"] == list(range(r["first_flag"], r["life_landings"] + 1)) or r["tested"][-1] is False
    # the fault's extra wear is invisible to Archard on the measured signals: its estimate diverges
    # (measured 1.6e-5 before the onset, 0.438 at the end); the health-state estimator, started at
    # the first flag, follows the true wear (monitor.prognostics)
    arch = np.abs(np.asarray(r["rul_archard"]) - np.asarray(r["rul_true"]))
    assert r["rul_err_max_before_onset"] < 1e-4 and 0.35 < arch.max() < 0.5
    assert r["rul_err_max"] < 0.05 and r["rul_err_max_after_detection"] < 0.05
    assert r["rul_interval_coverage"] >= 0.9


def test_cli_writes_json_csv_png(tmp_path):
    j, p, c = tmp_path / "f.json", tmp_path / "f.png", tmp_path / "f.csv"
    assert main(["--profile", "faulty", "--json", str(j), "--plot", str(p), "--csv", str(c), "--no-progress"]) == 0
    rec = json.loads(j.read_text())
    for k in (
        "profile",
        "seed",
        "life_landings",
        "onset_landing",
        "window_n",
        "alpha",
        "flags",
        "first_flag",
        "rul_true",
        "rul_est",
        "z",
        "mu_b_true",
        "mu_b_est",
        "c_e_est",
    ):
        assert k in rec
    assert rec["alpha"] == 1e-5 and rec["z"][0] is None
    # the sequential detector's statistic of every tested landing (>= 0), NaN (null) for the others
    assert len(rec["cusum"]) == rec["life_landings"]
    assert all((s is not None and s >= 0) == bool(t) for s, t in zip(rec["cusum"], rec["tested"], strict=True))
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(c.read_text().splitlines()) == rec["life_landings"] + 1


def test_monte_carlo_small():
    mc = monte_carlo(2, processes=2, progress=False)
    assert mc["stats"]["nominal"]["n"] == 2 and mc["stats"]["faulty"]["n"] == 2
    t = markdown_table(mc)
    assert "false alarms per life" in t and "detection delay" in t


@pytest.mark.slow
def test_detector_claims_hold_over_ten_seeds():
    """The README's Monte Carlo claims on seeds 0-9: no false alarm, every fault found within 7 landings."""
    mc = monte_carlo(10, processes=2, progress=False)
    nom, fau = mc["stats"]["nominal"], mc["stats"]["faulty"]
    assert nom["n"] == fau["n"] == 10
    assert nom["false_alarms_total"] == 0 and fau["false_alarms_total"] == 0
    assert fau["detected"] == 10 and fau["detected_within_7"] == 10
    assert fau["detection_delay_max"] <= 6  # landings after the onset landing (measured 3)
    assert fau["missed_after_first_flag_total"] == 0
    # every life within the spec's +-15 of the paper (measured 290-312 and 146-157)
    assert 303 - 15 <= nom["life_min"] and nom["life_max"] <= 303 + 15
    assert 154 - 15 <= fau["life_min"] and fau["life_max"] <= 154 + 15
    assert abs(nom["life_mean"] - 303) < 5 and abs(fau["life_mean"] - 154) < 5  # measured 303.2, 152.0
    assert nom["rul_err_max"] < 2e-4  # measured 6.7e-5
    assert nom["max_abs_z_healthy"] < nom["z_critical"]  # measured 4.01 < 4.42


def test_a_life_whose_last_landing_is_cut_short_by_the_end_of_life_is_monitored():
    """Seeds 164 and 191 end their lives 0.09 s into landing 301 (gamma_f reached): 9 braked
    samples, whose torque-observer friction estimate (about -0.04) is meaningless. The landing is
    too short to be tested; it once made the pipeline refuse the trace and the Monte Carlo of
    200 seeds crash."""
    from train.lives import run_lifetime_with_hums

    r = run_lifetime_with_hums("nominal", 164)
    assert r["life_landings"] == 301 and r["tested"][-1] is False and not r["flag"][-1]
    assert r["false_alarms"] == 0
