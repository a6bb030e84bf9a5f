"""brake sweep --search tpe: an Optuna study (TPE, pruning on validation scores) that resumes."""

from __future__ import annotations

import json

import pytest

from brake_env.params import SCENARIO_NAMES

SPACE = {"learning_rate": ("loguniform", 1e-4, 1e-3)}


@pytest.mark.sb3
def test_study_trains_resumes_and_flies_no_test_scenario(tmp_path, monkeypatch, flown):
    from train import training
    from train.tuning import study

    space = {**SPACE, "n_envs": ("choice", (16,))}
    kw = {"timesteps": 1024, "landings": 1, "reports": 1, "log": lambda m: None}
    doc = study("ppo_direct", space, 1, tmp_path, **kw)
    assert flown and not set(flown) & set(SCENARIO_NAMES)
    assert [t["trial"] for t in doc["trials"]] == [0]
    assert all(t["state"] == "complete" and t["val_usable_rate"] is not None for t in doc["trials"])
    assert (tmp_path / "study.db").is_file() and (tmp_path / "trial0" / "model.zip").is_file()
    assert "usable rate" in (tmp_path / "sweep.md").read_text()

    def no_training(*a, **k):
        raise AssertionError("a finished trial was trained again")

    monkeypatch.setattr(training, "train_config", no_training)
    again = study("ppo_direct", space, 1, tmp_path, **kw)
    assert [t["params"] for t in again["trials"]] == [t["params"] for t in doc["trials"]]
    with pytest.raises(ValueError, match="holds another sweep"):
        study("ppo_direct", space, 1, tmp_path, **{**kw, "landings": 2})


def test_pruner_stops_the_trials_behind_on_their_intermediate_scores(tmp_path, monkeypatch):
    """Training replaced by a script of validation scores: the median pruner cuts a trial whose
    first score is below the earlier trials' at the same step, and the study records it pruned."""
    from train import training
    from train.tuning import study

    scripted = iter([[0.9, 0.95], [0.8, 0.85], [0.1, 0.2], [0.88, 0.9]])
    stopped_at: list[int] = []

    def fake_train_config(cfg, seed, out, budget, params, every, landings, on_validation):
        from pathlib import Path

        scores = next(scripted)
        for k, v in enumerate(scores, 1):
            res = {"mean_return": v, "stop_rate": 1.0, "lock_rate": 0.0, "usable_rate": v, "timesteps": k * every}
            if on_validation(res) is False:
                stopped_at.append(k * every)
                break
        (Path(out)).mkdir(parents=True)
        return str(Path(out) / "model.zip")

    monkeypatch.setattr(training, "train_config", fake_train_config)
    doc = study("ppo_direct", SPACE, 4, tmp_path, timesteps=100, landings=1, reports=2, keep_models=False,
                log=lambda m: None)  # fmt: skip
    states = {t["trial"]: t["state"] for t in doc["trials"]}
    assert states == {0: "complete", 1: "complete", 2: "pruned", 3: "complete"}, states
    assert stopped_at == [50]
    assert [t["trial"] for t in doc["trials"]] == [0, 3, 1, 2]  # complete ranked, then pruned
    saved = json.loads((tmp_path / "sweep.json").read_text())
    assert saved["trials"][-1]["intermediate"] == {"50": {"val_return": 0.1, "val_stop_rate": 1.0,
                                                          "val_lock_rate": 0.0, "val_usable_rate": 0.1}}  # fmt: skip


@pytest.mark.parametrize(
    ("kw", "match"),
    [({"pruner": "asha"}, "pruner must be"), ({"reports": 0}, "reports must be"), ({"metric": "x"}, "metric must")],
)
def test_bad_study_settings_are_clear_errors(tmp_path, kw, match):
    from train.tuning import study

    with pytest.raises(ValueError, match=match):
        study("ppo_direct", SPACE, 1, tmp_path, **kw)


def test_ray_options_are_refused_with_a_tpe_search(tmp_path, capsys):
    from train.cli.sweep import main

    with pytest.raises(SystemExit) as ex:
        main(["--agent", "ppo_direct", "--param", "learning_rate=loguniform:1e-4:1e-3", "--workers", "3",
              "--out", str(tmp_path)])  # fmt: skip
    assert ex.value.code == 2 and "--workers is for --search random" in capsys.readouterr().err
