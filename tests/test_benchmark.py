"""brake-benchmark: the protocol runs end to end (--quick), resumes, and refuses bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from train.cli.benchmark import main
from train.protocol import eval_seeds, iqm_ci, probability_of_improvement, relative_to


@pytest.mark.sb3
@pytest.mark.slow
def test_quick_benchmark_writes_every_output_and_resumes(tmp_path, capsys):
    out = tmp_path / "bm"
    assert main(["--agent", "ppo_direct", "--quick", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in ("benchmark.json", "seeds.csv", "families.csv", "lifetimes.csv", "summary.md", "pareto.png",
                 "families.png", "aggregates.png", "profile.png", "improvement.png", "records.jsonl",
                 "pid_records.jsonl"):  # fmt: skip
        assert (out / name).is_file(), name
    doc = json.loads((out / "benchmark.json").read_text())
    assert doc["seeds"] == [0, 1] and len(doc["scenarios"]) == 32 and doc["wear"] == [0.0]
    for s in doc["seeds"]:  # trained, evaluated on seeds disjoint from the training seeds
        meta = json.loads((out / f"seed{s}" / "model.json").read_text())
        assert meta["seed"] == s and meta["env"] == "v1" and meta["status"] == "complete"
        assert min(doc["eval_seeds"][str(s)]) >= 100_000
    agg = doc["aggregate"]
    assert set(agg) >= {"stop_rate", "lock_rate", "stopping_distance_m", "tire_life_used_pct", "return"}
    assert {"stopping_distance_m_vs_pid", "brake_life_used_pct_vs_pid"} <= set(agg)
    for v in agg.values():
        assert not np.isfinite(v["iqm"]) or v["ci_low"] <= v["iqm"] <= v["ci_high"]
    assert doc["pid_aggregate"]["stop_rate"]["iqm"] == 1.0
    assert 0.0 <= doc["probability_of_improvement_over_pid"]["return"]["p"] <= 1.0
    assert [r["family"] for r in doc["families"]][0] == "dry_asphalt" and len(doc["lifetimes"]) == 2
    assert set(doc["by_wear"]) == {"0.0"} and "stopping_distance_m_vs_pid" in doc["by_wear"]["0.0"]
    assert set(doc["seeds_all_stopped_no_lock"]) <= {0, 1} and doc["wall_s_total"] >= doc["wall_s"]
    from train.reports.benchmark import main as table_main

    capsys.readouterr()
    assert table_main([str(out), "--by-wear"]) == 0
    assert "| ppo_direct | 0.0 |" in capsys.readouterr().out
    assert "IQM and mean over (seed, scenario) [95 % stratified bootstrap CI]" in printed
    assert (out / "summary.md").read_text().strip() in printed
    # a second run finds the models and the records: nothing is redone, the numbers are the same
    mtime = (out / "seed0" / "model.zip").stat().st_mtime
    assert main(["--agent", "ppo_direct", "--quick", "--out", str(out), "--no-lifetime"]) == 0
    assert (out / "seed0" / "model.zip").stat().st_mtime == mtime
    again = json.loads((out / "benchmark.json").read_text())
    assert again["aggregate"] == doc["aggregate"]
    # the folder's models belong to ppo_direct: another configuration is refused, not mixed in
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["--agent", "ppo_slip", "--quick", "--out", str(out)])
    assert e.value.code == 2 and "another configuration" in capsys.readouterr().err


def test_bad_input_is_refused_before_any_work(tmp_path, capsys):
    for args in (["--agent", "nope"], ["--agent", "pid", "--wear", "2"], ["--agent", "pid", "--seeds", "0"]):
        with pytest.raises(SystemExit) as e:
            main([*args, "--out", str(tmp_path / "x")])
        assert e.value.code == 2
    assert not (tmp_path / "x" / "benchmark.json").exists()


def test_statistics():
    rng = np.random.default_rng(0)
    x = rng.normal(1.0, 0.1, (5, 32))
    r = iqm_ci(x, reps=300)
    assert r["ci_low"] < r["iqm"] < r["ci_high"] and abs(r["iqm"] - 1.0) < 0.05 and r["n_tasks"] == 32
    assert probability_of_improvement(x + 1.0, x, reps=50)["p"] == 1.0
    assert relative_to(2 * x, x).mean() == pytest.approx(2.0, rel=0.05)
    assert eval_seeds(1, 3) == [100_100, 100_101, 100_102] and not set(eval_seeds(0, 5)) & set(range(100))


def _scalar_tags(folder):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (run,) = [p for p in folder.iterdir() if p.is_dir()]
    acc = EventAccumulator(str(run))
    acc.Reload()
    return set(acc.Tags()["scalars"])


@pytest.mark.sb3
@pytest.mark.slow
@pytest.mark.parametrize("mode", ["direct", "slip"])
def test_training_logs_landing_metrics_and_validation_evaluations(tmp_path, mode):
    """Both training paths (batched adapter, DummyVecEnv of wrapped envs) log per-landing metrics;
    the periodic validation evaluation logs val/ and saves the best model, loadable as any model."""
    from train.cli.train import main as train_main
    from train.policies import load_policy

    out, tb = tmp_path / "m", tmp_path / "tb"
    steps = 4096 if mode == "direct" else 12288  # the PID under the agent: landings end after ~7-30 s
    args = ["--action-mode", mode, "--timesteps", str(steps), "--n-envs", "8", "--eval-every", str(steps // 2)]
    args += ["--val-landings", "4", "--out", str(out)]
    assert train_main([*args, "--tensorboard", str(tb), "--scenarios", "light/dry_asphalt", "--no-progress"]) == 0
    tags = _scalar_tags(tb)
    for t in ("landing/stop_rate", "landing/lock_rate", "landing/peak_slip", "landing/tire_life_used_pct",
              "landing/rul_true", "val/mean_return", "val/stop_rate", "val/usable_rate"):  # fmt: skip
        assert t in tags, (t, sorted(tags))
    meta = json.loads((out / "model.json").read_text())
    assert [h["timesteps"] for h in meta["eval_history"]] == [steps // 2, steps]
    best = load_policy(str(out / "best" / "model.zip"))
    assert best.action_mode == mode and best.env == "v1"


@pytest.mark.sb3
@pytest.mark.slow
def test_rl_zoo_trains_and_replays_the_shipped_config(tmp_path):
    """python -m rl_zoo3.train with train/configs/ppo_direct.yml, then rl_zoo3.enjoy, then brake-eval of the
    RL Zoo model (its normalization found in the RL Zoo folder layout)."""
    import subprocess
    import sys
    from pathlib import Path

    from subproc import child_env

    from train.agent_config import builtin_configs
    from train.evaluation import evaluate

    conf = str(builtin_configs()["ppo_direct"])
    common = ["--algo", "ppo", "--env", "brake_env/AircraftBrake-v1", "--gym-packages", "brake_env"]
    run = [sys.executable, "-m", "rl_zoo3.train", *common, "--conf-file", conf, "-n", "512", "--log-folder", "logs"]
    p = subprocess.run([*run, "--seed", "0", "--vec-env", "dummy"], cwd=tmp_path, capture_output=True, text=True,
                       env=child_env())  # fmt: skip
    assert p.returncode == 0, p.stderr[-2000:]
    folder = tmp_path / "logs" / "ppo" / "brake_env-AircraftBrake-v1_1"
    assert (folder / "brake_env-AircraftBrake-v1.zip").is_file()
    enjoy = [sys.executable, "-m", "rl_zoo3.enjoy", *common, "-f", "logs", "--exp-id", "1", "-n", "200", "--no-render"]
    p = subprocess.run(enjoy, cwd=tmp_path, capture_output=True, text=True, env=child_env())
    # (it replays 200 steps with the saved normalization; "Mean reward" comes only if a landing ended)
    assert p.returncode == 0 and "Loading running average" in p.stdout, (p.stdout[-1000:], p.stderr[-2000:])
    records, summary = evaluate(
        str(Path(folder) / "brake_env-AircraftBrake-v1.zip"), "light/dry_asphalt", 0, algo="PPO", action_mode="direct"
    )
    assert summary["n_scenarios"] == 1


def test_shipped_configs_load():
    from train.agent_config import builtin_configs, load_config

    cfgs = {n: load_config(n) for n in builtin_configs()}
    assert {"ppo_direct", "ppo_slip", "ppo_residual"} <= set(cfgs)
    d = cfgs["ppo_direct"]
    assert (d.algo, d.action_mode, d.env, d.n_envs, d.timesteps, d.normalize) == (
        "PPO",
        "direct",
        "v1",
        64,
        2_000_000,
        True,
    )
    assert cfgs["ppo_slip"].action_mode == "slip" and cfgs["ppo_residual"].action_mode == "residual"
    assert d.hyperparams == {
        "n_steps": 64,
        "batch_size": 1024,
        "gamma": 0.995,
        "learning_rate": "lin_1e-4",
        "policy_kwargs": {"log_std_init": -1.5},
    }
    # the health question's arms: one recipe (trial e7's, with which they were benchmarked), ppo_direct's
    # but for its initial policy std
    arms = ("ppo_direct_aged", "ppo_direct_health", "ppo_direct_aged_remaining", "ppo_direct_health_remaining")
    for arm in arms:
        assert cfgs[arm].hyperparams == {**d.hyperparams, "policy_kwargs": {"log_std_init": -1.0}}
        assert cfgs[arm].timesteps == d.timesteps
    assert d.lock_min_speed == 1.5 and all(cfgs[a].lock_min_speed is None for a in arms)  # (e21's margin: ppo_direct)
    assert cfgs["ppo_direct_health_remaining"].wear_pricing == "remaining"
    assert cfgs["ppo_direct_health"].wear_pricing is None


def test_bad_configs_are_clear_errors(tmp_path):
    from train.agent_config import load_config

    cases = {
        "ppo_a.yml": "brake_env/AircraftBrake-v7:\n  n_timesteps: 10\n",
        "xyz_a.yml": "brake_env/AircraftBrake-v1:\n  n_timesteps: 10\n",
        "ppo_b.yml": "brake_env/AircraftBrake-v1:\n  n_envs: 2\n",
        "ppo_c.yml": "brake_env/AircraftBrake-v1:\n  n_timesteps: 10\n  env_wrapper: foo.Bar\n",
        "ppo_d.yml": "[1, 2",
        "ppo_e.yml": "brake_env/AircraftBrake-v1:\n  n_timesteps: 10\n  policy: CnnPolicy\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ValueError):
            load_config(tmp_path / name)
    with pytest.raises(ValueError, match="unknown agent configuration"):
        load_config("no_such_config")


def test_statistics_are_reproducible_and_leave_the_global_generator_alone():
    rng = np.random.default_rng(1)
    x = rng.random((5, 32))
    np.random.seed(123)
    before = np.random.random()
    np.random.seed(123)
    a, b = iqm_ci(x, reps=200), iqm_ci(x, reps=200)
    assert a == b and np.random.random() == before


def test_committed_reference_results_are_consistent():
    """benchmarks/: the committed JSON holds 5 seeds x 2 episodes x 3 wears, and a committed model runs
    on the env its metadata records."""
    from pathlib import Path

    from train.evaluation import evaluate

    root = Path(__file__).resolve().parents[1] / "benchmarks"
    for name in ("pid", "pid-adaptive", "ppo_slip", "ppo_residual", "ppo_direct"):
        doc = json.loads((root / name / "benchmark.json").read_text())
        assert doc["seeds"] == [0, 1, 2, 3, 4] and doc["episodes"] == 2 and doc["wear"] == [0.0, 0.5, 0.9]
        assert len(doc["lifetimes"]) == 5 and all(x["landings"] == x["life_landings"] > 250 for x in doc["lifetimes"])
    _, summary = evaluate(str(root / "ppo_direct" / "seed0" / "model.zip"), "light/dry_asphalt", 100_000)
    assert summary["n_scenarios"] == 1


def test_brake_train_config_sets_everything_and_refuses_contradictions(tmp_path, capsys):
    from train.cli.train import main as train_main

    out = tmp_path / "m"
    args = ["--config", "ppo_direct", "--timesteps", "256", "--out", str(out), "--scenarios", "light/ice"]
    assert train_main([*args, "--no-progress", "--eval-every", "0"]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert (meta["algo"], meta["action_mode"], meta["env"], meta["n_envs"], meta["normalize"]) == (
        "PPO",
        "direct",
        "v1",
        64,
        True,
    )
    hp = {"n_steps": 64, "batch_size": 1024, "learning_rate": "lin_1e-4", "policy_kwargs": {"log_std_init": -1.5}}
    assert meta["settings"]["hyperparams"] == hp and meta["gamma"] == 0.995
    for bad in (["--action-mode", "slip"], ["--env", "v0"], ["--n-envs", "8"], ["--gamma", "0.9"], ["--no-normalize"]):
        with pytest.raises(SystemExit) as e:
            train_main(["--config", "ppo_direct", "--out", str(tmp_path / "x"), *bad])
        assert e.value.code == 2 and "contradicts" in capsys.readouterr().err
