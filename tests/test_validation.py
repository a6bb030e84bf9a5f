"""The validation protocol: training, model selection and tuning never fly a test scenario."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brake_env.params import SCENARIO_NAMES


def test_validation_set_is_seeds_200000_on_three_wears():
    from train.protocol import EVAL_SEED_BASE
    from train.validation import VALIDATION_SEED_BASE, validation_set

    vset = validation_set(4)
    assert vset[:4] == tuple((VALIDATION_SEED_BASE + j, 0.0) for j in range(4))
    assert [w for _, w in vset] == [0.0] * 4 + [0.5] * 4 + [0.9] * 4
    assert VALIDATION_SEED_BASE > EVAL_SEED_BASE + 100 * 999 + 99  # above the evaluation seeds of seeds < 1000
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="validation landings"):
            validation_set(bad)
    with pytest.raises(ValueError, match="wear"):
        validation_set(2, (0.0, 1.0))


def test_batched_validation_equals_the_single_env(flown):
    """The batched validation pass flies exactly the landings the single env resets to (seeds,
    scenarios, wear), and none of them is a test scenario."""
    from train.common import load_policy
    from train.validation import validate_policy

    pid = load_policy("pid")
    single = validate_policy(pid, 3)
    n_single = len(flown)
    assert n_single == 9 and not set(flown) & set(SCENARIO_NAMES)
    assert single["stop_rate"] == 1.0 and set(single["by_wear"]) == {"0.0", "0.5", "0.9"}

    class Batched:  # the PID's law needs state: a batch of PIDs behind act_batch
        def __init__(self):
            self.pids = None

        def __call__(self, obs, start):
            if self.pids is None:
                self.pids = [load_policy("pid") for _ in obs]
            for p, s in zip(self.pids, start, strict=True):
                if s:
                    p.reset()
            return np.stack([p(o) for p, o in zip(self.pids, obs, strict=True)])

    pid.act_batch = Batched()
    batched = validate_policy(pid, 3)
    assert flown[n_single : n_single + 9] == flown[:n_single]  # the same landings, in the same order
    assert json.dumps(batched, sort_keys=True) == json.dumps(single, sort_keys=True)


@pytest.mark.sb3
def test_training_selection_and_tuning_fly_no_test_scenario(tmp_path, flown):
    """brake train's periodic evaluation, its best/ model and a sweep trial's score: every landing
    any env begins in those paths is drawn from the training distribution, none is a test scenario
    (the final brake-eval is the only test-split flight, and it is not run here)."""
    from train.sweeps import validate
    from train.training import train

    out = tmp_path / "m"
    hp = {"n_steps": 128, "batch_size": 128, "n_epochs": 1}
    meta = train("PPO", 1024, 4, 0, out, "direct", None, False, eval_every=512, val_landings=2, hyperparams=hp)
    assert flown and not set(flown) & set(SCENARIO_NAMES), sorted(set(flown) & set(SCENARIO_NAMES))
    hist = meta["eval_history"]
    assert [h["timesteps"] for h in hist] == [512, 1024]
    assert all(set(h["by_wear"]) == {"0.0", "0.5", "0.9"} for h in hist)
    assert meta["validation"] == {"seed_base": 200_000, "landings": 2, "wear": [0.0, 0.5, 0.9]}
    assert "time_to_usable" in meta
    best = json.loads((out / "best" / "model.json").read_text())
    assert best["validation"]["timesteps"] in (512, 1024)
    before = len(flown)
    scores = validate(str(out / "best" / "model.zip"), 2)
    assert len(flown) - before >= 6 and not set(flown) & set(SCENARIO_NAMES)  # (+ autoresets)
    assert set(scores) == {"val_return", "val_stop_rate", "val_lock_rate", "val_usable_rate"}


def test_time_to_usable_column_reads_the_seeds_validation():
    """brake benchmark validates its trainings (every 5 % of the steps) and brake report benchmark
    shows the median time to a usable anti-skid over the seeds that became usable."""
    from train.protocol import usable_eval_every
    from train.reports.benchmark import _usable

    assert usable_eval_every(2048) == 0 and usable_eval_every(6_000_000) == 300_000
    assert _usable([{"seed": 0}, {"seed": 1}]) == "-"  # trained before the validation protocol
    seeds = [{"validated": True, "usable_after_steps": s, "usable_after_s": t} for s, t in ((4e5, 20), (6e5, 30))]
    seeds.append({"validated": True, "usable_after_steps": None, "usable_after_s": None})
    assert _usable(seeds) == "500,000 steps, 25 s (2 of 3)"
    assert _usable(seeds[2:]) == "never (0 of 1)"


def test_benchmark_judges_the_validation_selected_checkpoint(tmp_path):
    """brake benchmark judges seed<k>/best/ (chosen on validation landings only) where the seed's
    training was validated, its final model otherwise (--select final, or a seed trained before
    the validation protocol); the time to usable is read from the training's own record."""
    import json

    from train.protocol import _planned, seed_model, time_to_usable

    d = tmp_path / "seed0"
    assert seed_model(tmp_path, 0) == str(d / "best" / "model.zip")  # planned: validated, not trained yet
    assert seed_model(tmp_path, 0, validated=False) == str(d / "model.zip")  # a --quick training
    assert seed_model(tmp_path, 0, "final") == str(d / "model.zip")
    d.mkdir()
    (d / "model.zip").write_bytes(b"x")
    (d / "model.json").write_text(json.dumps({"time_to_usable": {"timesteps": 400000, "train_seconds": 30.0}}))
    assert seed_model(tmp_path, 0) == str(d / "model.zip")  # trained without best/: the final model
    (d / "best").mkdir()
    (d / "best" / "model.zip").write_bytes(b"x")
    (d / "best" / "model.json").write_text(json.dumps({"status": "best"}))
    assert _planned("ppo_direct", 1, tmp_path) == {0: str(d / "best" / "model.zip")}
    assert _planned("pid", 2, tmp_path) == {0: "pid", 1: "pid"}
    assert time_to_usable(seed_model(tmp_path, 0)) == {"timesteps": 400000, "train_seconds": 30.0}
    with pytest.raises(ValueError, match="selection"):
        seed_model(tmp_path, 0, "last")


def test_validation_landings_are_stratified_by_runway_family():
    """Validation landing j is of family j mod 8 (friction order), drawn from the training
    distribution: every family weighs the same, as in the test set, and none is a test scenario."""
    from brake_env.splits import FRICTION_ORDER, family_of, get_split
    from train.validation import validation_scenarios

    sc = validation_scenarios("v1", 16)
    assert [family_of(s.runway.name) for s in sc] == list(FRICTION_ORDER) * 2
    assert not {s.name for s in sc} & set(SCENARIO_NAMES)
    assert [s.name for s in validation_scenarios("v1", 16)] == [s.name for s in sc]  # deterministic
    held = validation_scenarios("v1-unseen-runways", 6)
    assert "snow" not in {family_of(s.runway.name) for s in held} and len(held) == 6
    assert validation_scenarios("paper32", 4) is None  # fixed pool: the reset seed draws
    with pytest.raises(ValueError, match="family"):
        get_split("v1-unseen-runways").train_distribution().draw(np.random.default_rng(0), family="snow")


def test_edge_scenarios_are_the_lowest_family_drawn_and_on_its_own_set():
    from brake_env.params import RUNWAYS
    from train.validation import edge_scenarios

    sc = edge_scenarios("v1", 5)
    drawn, edge = sc[:5], sc[5:]
    assert all(s.runway.name.startswith("ice~") for s in drawn)
    ice = next(r for r in RUNWAYS if r.name == "ice")
    assert all(e.runway == ice and e.config == d.config for d, e in zip(drawn, edge, strict=True))
    assert not {s.name for s in sc} & set(SCENARIO_NAMES)  # drawn aircraft: never a test scenario
    assert edge_scenarios("paper32") is None


def _fake_run(root, final_usable=True):
    """A training folder with best/ and a final model (placeholder files)."""
    (root / "best").mkdir(parents=True)
    for d, steps in ((root, 2000), (root / "best", 1000)):
        (d / "model.zip").write_bytes(b"zip%d" % steps)
        (d / "vecnormalize.pkl").write_bytes(b"pkl%d" % steps)
        hist = [{"timesteps": 2000, "usable": final_usable}]
        (d / "model.json").write_text(json.dumps({"num_timesteps": steps, "status": "x", "eval_history": hist}))


@pytest.mark.parametrize("final_rate, final_usable, chosen", [(1.0, True, "final"), (0.9, True, "best"),
                                                               (1.0, False, "best")])  # fmt: skip
def test_confirm_best_keeps_best_unless_the_final_model_is_strictly_safer_on_the_edge(
    tmp_path, monkeypatch, final_rate, final_usable, chosen
):
    import train.validation as V

    _fake_run(tmp_path, final_usable)
    rates = {"best": 0.9, "model.zip": final_rate}

    def fake(spec, landings=16):
        r = rates["best" if "/best/" in str(spec).replace("\\", "/") else "model.zip"]
        return {"usable_rate": r, "lock_rate": 1 - r, "stop_rate": 1.0, "mean_return": 0.1}

    monkeypatch.setattr(V, "edge_check", fake)
    rec = V.confirm_best(tmp_path)
    assert rec["chosen"] == chosen and rec["final_usable_on_validation"] == final_usable
    want = b"zip2000" if chosen == "final" else b"zip1000"
    assert (tmp_path / "best" / "model.zip").read_bytes() == want
    assert json.loads((tmp_path / "best" / "model.json").read_text())["edge_check"] == rec
    assert json.loads((tmp_path / "model.json").read_text())["edge_check"] == rec
    assert sorted(p.name for p in tmp_path.iterdir()) == ["best", "model.json", "model.zip", "vecnormalize.pkl"]
