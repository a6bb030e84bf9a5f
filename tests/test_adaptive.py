"""The runway-adaptive classical anti-skid (peak-seeking slip reference under the PID)."""

from __future__ import annotations

import numpy as np
import pytest

from baselines import PeakSeekingParams, PeakSeekingPolicy, PIDPolicy
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SCENARIOS


def fly(scenario: str, policy, seed: int = 0):
    env = AircraftBrakeEnv(scenario=scenario, version=1)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    refs = []
    while True:
        obs, r, te, tr, info = env.step(policy(obs))
        refs.append(getattr(policy, "reference", 0.07))
        if te or tr:
            return info["landing"], np.array(refs)


def runway(name: str):
    return [s.name for s in SCENARIOS if s.runway.name == name]


def test_it_climbs_the_cobblestone_friction_curve_and_stops_much_shorter():
    pid = np.mean([fly(s, PIDPolicy())[0]["stopping_distance_m"] for s in runway("dry_cobblestone")])
    out = [fly(s, PeakSeekingPolicy()) for s in runway("dry_cobblestone")]
    assert all(land["stopped"] for land, _ in out)
    ada = np.mean([land["stopping_distance_m"] for land, _ in out])
    assert ada < 0.75 * pid, (ada, pid)  # measured 239 m against 391 m
    assert all(refs.max() > 0.2 for _, refs in out)


def test_on_flat_curves_it_stays_low_and_it_never_locks():
    for s in runway("ice"):
        land, refs = fly(s, PeakSeekingPolicy())
        assert land["stopped"] and refs.mean() < 0.1
    locks = [s.name for s in SCENARIOS if fly(s.name, PeakSeekingPolicy(), seed=1)[0]["locked"]]
    assert locks == []


def test_deterministic_and_validated():
    a = fly("medium_a/wet_cobblestone", PeakSeekingPolicy(), seed=3)[1]
    b = fly("medium_a/wet_cobblestone", PeakSeekingPolicy(), seed=3)[1]
    assert np.array_equal(a, b)
    with pytest.raises(ValueError):
        PeakSeekingPolicy()(np.zeros(7, np.float32))
    for bad in ({"step": 0.0}, {"low": 0.2, "start": 0.07}, {"window": float("nan")}):
        with pytest.raises(ValueError):
            PeakSeekingParams(**bad)


def test_the_settings_search_scores_on_validation_landings_and_ranks_them():
    from train.fit.adaptive import GRID, score, search

    rows = search(4, {"step": (0.02, 0.03), "window": (0.3,), "lock_margin": (0.1,)}, log=lambda m: None)
    assert [r["settings"]["step"] for r in rows] != [] and len(rows) == 2
    assert rows[0]["score"] <= rows[1]["score"] or np.isnan(rows[1]["score"])
    r = score({"step": 0.02}, 2)
    assert r["failures"] == 0 and set(r["families"]) and np.isfinite(r["score"])
    assert set(GRID) <= set(PeakSeekingParams.__dataclass_fields__)
