"""The validation protocol: training, model selection and tuning never fly a test scenario."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from brake_env.params import SCENARIO_NAMES

ROOT = Path(__file__).resolve().parents[1]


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
    from train.policies import load_policy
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


def test_edge_set_is_every_family_on_its_own_set_under_drawn_aircraft():
    from brake_env.params import RUNWAYS
    from brake_env.splits import FRICTION_ORDER, family_of
    from train.protocol import EVAL_SEED_BASE
    from train.validation import VALIDATION_SEED_BASE, edge_scenarios, edge_seeds

    sc = edge_scenarios("v1", 3)
    assert [family_of(s.runway.name) for s in sc] == [f for f in FRICTION_ORDER for _ in range(3)]
    own = {r.name: r for r in RUNWAYS}
    assert all(s.runway == own[s.runway.name] for s in sc)  # the family's own Burckhardt set (u = 0)
    assert len({s.config.mass for s in sc}) == len(sc)  # drawn aircraft
    assert not {s.name for s in sc} & set(SCENARIO_NAMES)  # never a test scenario
    assert [s.name for s in edge_scenarios("v1", 3)] == [s.name for s in sc]  # deterministic
    seeds = edge_seeds("v1", 3)
    assert len(set(seeds)) == len(sc) and min(seeds) > VALIDATION_SEED_BASE + 99_999 > EVAL_SEED_BASE
    held = edge_scenarios("v1-unseen-runways", 2)
    assert len(held) == 12 and "snow" not in {family_of(s.runway.name) for s in held}
    assert edge_scenarios("paper32") is None
    with pytest.raises(ValueError, match="at most 100"):
        edge_scenarios("v1", 101)


def test_selection_ranks_usable_passes_by_the_edge_set():
    from train.validation import rank, selection_key

    def p(usable_rate, ret, edge=None, flown=True):
        r = {"usable_rate": usable_rate, "mean_return": ret}
        if flown:
            r["edge"] = None if edge is None else {"usable_rate": edge}
        return r

    passes = [p(0.9, 5.0), p(1.0, 3.0, 0.97), p(1.0, 1.0, 0.99), p(1.0, 2.0, 0.99)]
    assert max(passes, key=selection_key) is passes[3]  # the edge first, then the return
    assert selection_key(p(0.95, 9.0)) < selection_key(p(1.0, 0.0, 0.0))
    assert selection_key(p(1.0, 2.0, flown=False)) == rank(p(1.0, 2.0, flown=False))  # no edge set: as before


@pytest.mark.sb3
def test_edge_check_training_flies_the_edge_set_and_selects_by_it(tmp_path, flown, monkeypatch):
    """brake train --edge-check: a pass with every validation landing usable also flies the edge set
    (here 1 aircraft per family), never a test scenario, and best/ is the pass safest on it."""
    import train.validation as V
    from train.training import train

    passes = iter([(1.0, 0.5, 2.0), (1.0, 0.9, 1.0), (0.5, None, 5.0)])  # (usable rate, edge usable rate, return)
    real_score, edge = V.score, {}

    def score(lands, wear=V.VALIDATION_WEAR):
        res = real_score(lands, wear)
        if len(lands) == 6:  # a validation pass (2 landings x 3 wears): scripted usable rates
            ur, edge["rate"], ret = next(passes)
            res.update(usable_rate=ur, usable=ur == 1.0, mean_return=ret)
        else:  # the edge set's landings, flown for real
            assert len(lands) == 8 * 3
            res["usable_rate"] = edge["rate"]
        return res

    monkeypatch.setattr(V, "score", score)
    monkeypatch.setattr(V, "EDGE_LANDINGS", 1)
    out = tmp_path / "m"
    hp = {"n_steps": 64, "batch_size": 64, "n_epochs": 1}
    meta = train("PPO", 768, 4, 0, out, "direct", None, False, eval_every=256, val_landings=2, hyperparams=hp,
                 env="v1", edge_check=True)  # fmt: skip
    assert not set(flown) & set(SCENARIO_NAMES)
    assert [(h["edge"] or {}).get("usable_rate") for h in meta["eval_history"]] == [0.5, 0.9, None]
    assert meta["validation"]["edge"] == {"seed_base": 300_000, "per_family": 1, "landings": 24}
    best = json.loads((out / "best" / "model.json").read_text())
    assert best["validation"]["timesteps"] == 512  # the safer pass on the edge, not the higher return
    with pytest.raises(ValueError, match="eval_every"):
        train("PPO", 256, 4, 0, tmp_path / "n", "direct", None, False, env="v1", edge_check=True)


def test_brake_train_edge_check_needs_validation_passes(tmp_path, capsys):
    from train.cli.train import main as train_main

    with pytest.raises(SystemExit) as e:
        train_main(["--out", str(tmp_path / "a"), "--timesteps", "64", "--no-progress", "--edge-check",
                    "--eval-every", "0"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 2 and len(err) == 1 and "--edge-check" in err[-1] and "--eval-every" in err[-1], err
    assert not (tmp_path / "a").exists() or not (tmp_path / "a" / "model.zip").exists()


@pytest.mark.sb3
@pytest.mark.parametrize("name", ["ppo_direct", "ppo_direct_health"])
def test_parked_pass_with_the_mean_action_is_the_pass_before(name):
    """A validation pass parks each sub-env after its landing and predicts through
    ``model_predictor`` (a PPO's mean action without ``predict``'s machinery): the same landings,
    bit for bit, as ``model.predict`` with every sub-env stepped to the end (the loop before)."""
    from stable_baselines3 import PPO

    from train.policies import load_policy
    from train.validation import _fly_reset, model_predictor, reset_validation, validation_vec_env

    path = f"{ROOT}/models/{name}.zip"
    pol, model = load_policy(path), PPO.load(path, device="cpu")
    venv = validation_vec_env({"action_mode": "direct", "env": pol.env, **pol.env_kwargs, "normalize": False}, 4)
    base = venv.venv.venv  # (VecMonitor over the adapter over the vector env)
    runs = []
    for predict, park in ((lambda o, st, s: model.predict(o, state=st, episode_start=s, deterministic=True), False),
                          (model_predictor(model), True)):  # fmt: skip
        obs = reset_validation(venv, 4)
        lands = _fly_reset(lambda o, st, s, p=predict: p(pol.normalize(o), st, s), venv, obs, park)
        runs.append((json.dumps(lands, sort_keys=True, default=str), base.active.copy()))
    venv.close()
    assert runs[0][0] == runs[1][0]
    assert runs[0][1].all() and not runs[1][1].any()  # (parked: no sub-env stepped after its landing)


def test_checked_mean_is_trusted_only_after_it_gave_predicts_actions(monkeypatch):
    """The shared shortcut check of sb3_actor and model_predictor: a mean that gives predict's
    actions on the first batch is used from then on; one that differs is never used."""
    from stable_baselines3 import PPO

    import train.policies.sb3 as common
    from train.sb3_vec import BrakeSB3VecEnv

    model = PPO("MlpPolicy", BrakeSB3VecEnv(4, seed=0, version=1), n_steps=8, batch_size=32, seed=0, device="cpu")
    obs = np.random.default_rng(0).uniform(0, 1, (6, model.observation_space.shape[0])).astype(np.float32)
    good = common.checked_mean(model)
    assert np.array_equal(good(obs), model.predict(obs, deterministic=True)[0])
    assert good(obs[:2]) is not None
    exact = common._gaussian_mean
    monkeypatch.setattr(common, "_gaussian_mean", lambda m: lambda x: exact(m)(x) + np.float32(1e-3))
    bad = common.checked_mean(model)
    assert bad(obs) is None and bad(obs) is None  # (and stays off)
    from train.validation import model_predictor

    a, _ = model_predictor(model)(obs, None, np.ones(6, bool))  # falls back on predict
    assert np.array_equal(a, model.predict(obs, deterministic=True)[0])
