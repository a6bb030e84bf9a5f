"""The shipped calibration constants are what brake-calibrate's procedure gives."""

import numpy as np

from brake_env.calibrate import TARGET_FAULTY, TARGET_NOMINAL
from brake_env.lifetime import lifetime_length
from brake_env.wear import calibration


def test_calibration_file_is_consistent():
    cal = calibration()
    assert cal["produced_by"].startswith("brake-calibrate")
    assert cal["target_nominal_life"] == TARGET_NOMINAL == 303
    assert abs(cal["check"]["nominal_life_mean"] - 303) < 5
    assert abs(cal["check"]["faulty_life_mean"] - 154) < 5


def test_shipped_gamma_f_gives_the_paper_lives_on_calibration_seeds():
    seeds = calibration()["seeds"][:3]
    nominal = np.mean([lifetime_length("nominal", s) for s in seeds])
    faulty = np.mean([lifetime_length("faulty", s) for s in seeds])
    assert abs(nominal - TARGET_NOMINAL) <= 15
    assert abs(faulty - TARGET_FAULTY) <= 15
