"""Lockstep lives (baselines.lockstep, train.lives.run_lives_with_hums): each life is the single run's."""

from __future__ import annotations

import json

import numpy as np
import pytest

from baselines.lifetime import iter_lifetime
from baselines.lockstep import Life, iter_lives
from brake_env.params import SimulationParams
from train.lives import run_lifetime_with_hums, run_lives_with_hums
from train.montecarlo import monte_carlo


def _strip(r):
    return json.dumps({k: v for k, v in r.items() if k != "elapsed_s"}, sort_keys=True, default=str)


def test_lockstep_lives_equal_single_lives_landing_by_landing():
    lives = [
        Life("nominal", 11),
        Life("faulty", 4),
        Life("nominal", 5, "wheel_spikes:probability=0.01+slow_valve:factor=0.5,onset_landing=30"),
        Life("nominal", 6, "runway_patches:patches=200/ice"),
        Life("nominal", 7, gamma_f=2e9),
    ]
    got = {j: [] for j in range(len(lives))}
    brakes = {}
    for j, summ, res in iter_lives(lives, lanes=3, max_landings=60):  # fewer lanes than lives: lanes reused
        if summ is None:
            brakes[j] = res
        else:
            got[j].append((summ, res.trace))
    assert sorted(brakes) == list(range(len(lives)))
    for j, life in enumerate(lives):
        ref = iter_lifetime(life.profile, life.seed, record=True, faults=life.faults, gamma_f=life.gamma_f)
        ref = [next(ref) for _ in range(len(got[j]))]
        assert len(got[j]) == (60 if not brakes[j].worn_out else brakes[j].landings)
        for (a, ta), (b, rb) in zip(got[j], ref, strict=True):
            assert a == b
            assert np.array_equal(ta, rb.trace)


def test_lockstep_lives_with_the_hums_equal_single_runs():
    lives = [("faulty", 1, None), ("nominal", 3, "pressure_bias:bias=2e5")]
    got = dict(run_lives_with_hums(lives, lanes=2))
    for j, (p, s, f) in enumerate(lives):
        assert _strip(got[j]) == _strip(run_lifetime_with_hums(p, s, faults=f))
    short = dict(run_lives_with_hums([("nominal", 2, None)], max_landings=40))
    ref = run_lifetime_with_hums("nominal", 2, max_landings=40)
    assert _strip(short[0]) == _strip(ref) and not short[0]["worn_out"] and short[0]["life_landings"] == 40


def test_monte_carlo_in_lockstep_equals_one_by_one():
    a = monte_carlo(1, processes=2, progress=False, lanes=1)
    b = monte_carlo(1, processes=1, progress=False, lanes=2)  # (both lives in one lockstep chunk)
    assert [_strip(x) for x in a["lives"]] == [_strip(x) for x in b["lives"]]
    assert a["stats"] == b["stats"] and b["lanes"] == 2


def test_lockstep_argument_errors():
    with pytest.raises(ValueError, match="lanes"):
        list(iter_lives([Life()], lanes=0))
    with pytest.raises(ValueError, match="max_landings"):
        list(iter_lives([Life()], max_landings=0))
    with pytest.raises(TypeError, match="Life"):
        list(iter_lives([("nominal", 0)]))
    with pytest.raises(ValueError, match="fault"):
        list(iter_lives([Life("nominal", 0, "no_such_fault")]))
    with pytest.raises(ValueError, match="profile"):
        list(run_lives_with_hums([("worn", 0, None)]))
    with pytest.raises(ValueError, match="lanes"):
        monte_carlo(1, progress=False, lanes=0)
    assert list(iter_lives([], lanes=4)) == []


def test_lockstep_lives_with_other_simulation_settings():
    lives = [
        Life("nominal", 1),
        Life("nominal", 2, sim=SimulationParams(control_period=0.02, substeps=20)),
        Life("nominal", 3, sim=SimulationParams(substeps=5)),
    ]
    for lanes in (1, 3):  # one lane (the lives take turns), one block with three sub-step counts
        got = {j: [] for j in range(len(lives))}
        for j, summ, res in iter_lives(lives, lanes=lanes, max_landings=4):
            if summ is not None:
                got[j].append((summ, res.trace))
        for j, life in enumerate(lives):
            ref = iter_lifetime(life.profile, life.seed, record=True, sim=life.sim)
            assert len(got[j]) == 4
            for a, ta in got[j]:
                b = next(ref)
                assert a == b[0] and np.array_equal(ta, b[1].trace)


def test_cli_lanes(tmp_path, capsys):
    from life_cli import life_main as main

    for bad in (["--lanes", "4"], ["--monte-carlo", "1", "--lanes", "0"]):  # (a single life: --lanes is for K lives)
        with pytest.raises(SystemExit) as e:
            main(bad)
        assert e.value.code == 2
    assert "unrecognized arguments: --lanes" in capsys.readouterr().err  # (brake life one has no --lanes)
    out = tmp_path / "mc.json"
    assert main(["--monte-carlo", "1", "--lanes", "2", "--json", str(out), "--no-progress", "--processes", "1"]) == 0
    assert json.loads(out.read_text())["lanes"] == 2


def test_fault_table_lives_in_lockstep_equal_one_by_one():
    from train.fault_study import _life, _lives

    chunk = [("pressure_bias", 0, 55), ("wheel_stuck", 1, 55), ("nominal", 2, 55), ("mu_step", 0, 55)]
    lock = _lives([chunk[0], chunk[1], chunk[3]])
    one = [_life(x) for x in (chunk[0], chunk[1], chunk[3])]
    assert lock == one
    assert [r["landings"] for r in lock][:2] == [55, 55]  # the short lives stop at window_end


def test_life_lengths_are_lifetime_lengths_with_a_degradation_profile():
    from baselines.lifetime import lifetime_length
    from baselines.lockstep import life_lengths
    from brake_env.wear import DegradationProfile

    prof = DegradationProfile("faulty", 3, 40.0, 0.0, 0.0)  # (a brake wearing out in a few landings)
    lives = [Life("faulty", s, degradation=prof) for s in (5, 6, 7)]
    want = [lifetime_length("faulty", s, degradation=prof) for s in (5, 6, 7)]
    assert life_lengths(lives, lanes=2) == want and max(want) < 30
    with pytest.raises(RuntimeError, match=r"lives\[0\]: brake not worn out after 2 landings"):
        life_lengths([Life("nominal", 0, max_landings=2)])
