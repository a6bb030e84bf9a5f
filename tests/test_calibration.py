"""The shipped calibration constants are what brake-calibrate's procedure gives (paper 4.2/4.3 targets)."""

import numpy as np
import pytest

from baselines.lifetime import lifetime_length
from brake_env.wear import calibration

NOMINAL_LIFE, FAULTY_LIFE = 303, 154  # paper 4.2 and 4.3


@pytest.mark.pin
def test_calibration_file_is_consistent():
    cal = calibration()
    assert cal["produced_by"].startswith("brake-calibrate")
    assert cal["target_nominal_life"] == NOMINAL_LIFE and cal["target_faulty_life"] == FAULTY_LIFE
    # mean life over the 16 calibration seeds (measured 303.19 and 154.00)
    assert abs(cal["check"]["nominal_life_mean"] - NOMINAL_LIFE) < 1.0
    assert abs(cal["check"]["faulty_life_mean"] - FAULTY_LIFE) < 1.0
    assert cal["faulty"]["onset_landing"] == 50 and cal["faulty"]["mu_drop_per_landing"] == 0.012


@pytest.mark.pin
def test_shipped_constants_give_the_recorded_lives_on_calibration_seeds():
    """Three calibration seeds land exactly the lives recorded when the constants were produced."""
    seeds = calibration()["seeds"][:3]
    nominal = [lifetime_length("nominal", s) for s in seeds]
    faulty = [lifetime_length("faulty", s) for s in seeds]
    assert nominal == [293, 298, 301] and faulty == [153, 153, 152]
    assert abs(np.mean(nominal) - NOMINAL_LIFE) <= 15 and abs(np.mean(faulty) - FAULTY_LIFE) <= 15


@pytest.mark.slow
def test_brake_calibrate_check_recomputes_the_shipped_constants(capsys):
    """brake-calibrate --check reruns the whole calibration (about 1 min) and compares (rel 1e-9)."""
    from baselines.calibrate import main

    assert main(["--check"]) == 0
    out = capsys.readouterr().out
    assert "brake calibration reproduced" in out and "relative tolerance 1e-09" in out.replace("1e-9", "1e-09")
