import json

import numpy as np
import pytest

from brake_env.params import CONFIGS, RUNWAYS, SCENARIOS, BrakeParams, get_scenario, select_scenarios
from brake_env.wear import BrakeState, calibration, profile


def test_pool_is_32_scenarios_of_table1_and_eight_runways():
    assert len(CONFIGS) == 4 and len(RUNWAYS) == 8 and len(SCENARIOS) == 32
    assert [(c.mass, c.touchdown_speed) for c in CONFIGS] == [(2800, 49), (3150, 52), (3300, 53), (4450, 61)]
    assert len({s.name for s in SCENARIOS}) == 32


def test_scenario_lookup_and_errors():
    assert get_scenario("heavy/ice").index == 31
    assert get_scenario(("light", "snow")).name == "light/snow"
    assert get_scenario(np.int64(3)).index == 3
    with pytest.raises(ValueError, match="unknown scenario"):
        get_scenario("heavy/lava")
    with pytest.raises(ValueError, match="out of range"):
        get_scenario(32)
    assert len(select_scenarios("ice")) == 4 and len(select_scenarios("heavy")) == 8
    with pytest.raises(ValueError):
        select_scenarios("nonsense")


def test_peak_slip_of_burckhardt_sets():
    dry = get_scenario("light/dry_asphalt").runway
    lam = dry.peak_slip
    eps = 1e-4
    assert dry.mu(lam) >= dry.mu(lam - eps) and dry.mu(lam) >= dry.mu(lam + eps)
    assert get_scenario("light/ice").runway.peak_slip == 1.0


def test_mu_level_has_four_monotone_phases():
    b = BrakeParams()
    xs = np.linspace(0, 1, 101)
    ys = np.array([b.mu_level(x) for x in xs])
    assert ys[0] < ys[8]  # bedding-in
    assert np.all(np.diff(ys[8:]) <= 0)  # then falling
    assert ys[-1] == pytest.approx(b.mu_phase_levels[-1])


def test_brake_state_round_trip(tmp_path):
    s = BrakeState(gamma=1.5e9, landings=7, energy=2e7, profile="faulty")
    p = tmp_path / "b.json"
    s.save(p)
    assert BrakeState.load(p) == s
    assert s.rul == pytest.approx(1 - 1.5e9 / s.gamma_f)


@pytest.mark.parametrize(
    "mutate, msg",
    [
        (lambda d: d.update(version=99), "version"),
        (lambda d: d.update(format="x"), "not a brake state"),
        (lambda d: d.pop("gamma"), "missing"),
        (lambda d: d.update(extra=1), "unexpected"),
        (lambda d: d.update(gamma=-1.0), "gamma"),
        (lambda d: d.update(gamma="a lot"), "gamma"),
        (lambda d: d.update(landings=2.5), "landings"),
        (lambda d: d.update(profile="melting"), "profile"),
        (lambda d: d.update(gamma_f=float("nan")), "gamma_f"),
    ],
)
def test_corrupt_brake_states_are_rejected(tmp_path, mutate, msg):
    d = BrakeState(gamma=1.0).to_dict()
    mutate(d)
    p = tmp_path / "b.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ValueError, match=msg):
        BrakeState.load(p)


def test_corrupt_json_file(tmp_path):
    p = tmp_path / "b.json"
    p.write_text("{not json")
    with pytest.raises(ValueError, match="corrupt"):
        BrakeState.load(p)


def test_profiles_from_calibration():
    f = profile("faulty")
    cal = calibration()
    assert f.onset_landing == 50 and f.wear_rate(50) == 1.0 and f.wear_rate(51) == cal["faulty"]["wear_multiplier"]
    assert f.mu_drop(50) == 0.0 and f.mu_drop(52) > 0.0
    assert profile("nominal").wear_rate(200) == 1.0
    with pytest.raises(ValueError):
        profile("exploding")
