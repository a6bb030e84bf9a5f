import json

import numpy as np
import pytest

from train.cli.eval import main as eval_main
from train.cli.train import main as train_main


def test_brake_eval_pid_all_scenarios(pid_eval):
    data, table, csv = pid_eval
    assert len(data["records"]) == 32
    need = {
        "config",
        "runway",
        "stopped",
        "locked",
        "stopping_distance_m",
        "stopping_time_s",
        "slip_rmse",
        "peak_slip",
        "brake_energy_J",
        "wear_gamma",
    }
    assert all(need <= set(r) for r in data["records"])
    assert all(r["stopped"] and not r["locked"] for r in data["records"])
    assert data["summary"]["n_stopped"] == 32 and data["summary"]["n_locked"] == 0
    assert len(csv.read_text().splitlines()) == 33
    assert table.startswith("| scenario |") and "heavy/ice" in table


def test_brake_eval_rejects_unknown_names():
    with pytest.raises(SystemExit):
        eval_main(["--scenarios", "heavy/lava", "--no-progress"])
    with pytest.raises(SystemExit):
        eval_main(["--policy", "telepathy", "--no-progress"])


def test_full_brake_policy_locks(tmp_path):
    out = tmp_path / "full.json"
    eval_main(["--policy", "full", "--scenarios", "ice", "--json", str(out), "--no-progress"])
    assert all(r["locked"] for r in json.loads(out.read_text())["records"])


@pytest.mark.sb3
@pytest.mark.parametrize("mode", ["direct", "residual"])
def test_brake_train_smoke(tmp_path, capsys, mode):
    out = tmp_path / "agent"
    args = ["--timesteps", "256", "--n-envs", "2", "--out", str(out), "--action-mode", mode]
    assert train_main([*args, "--scenarios", "light/dry_asphalt", "--no-progress"]) == 0
    assert (out / "model.zip").exists()
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["meta"]["vec_env"] == "batched"  # (every action mode trains on the batched adapter)
    assert ev["pid"]["summary"]["n_stopped"] == 1
    assert len(ev["agent"]["records"]) == 1
    assert f"PPO ({mode})" in capsys.readouterr().out
    meta = json.loads((out / "model.json").read_text())
    if mode == "direct":  # without --config, the direct mode trains the shipped, tuned recipe
        from train.agent_config import load_config

        recipe = dict(load_config("ppo_direct").hyperparams)
        assert meta["gamma"] == recipe.pop("gamma")
        sized = ("n_steps", "batch_size")  # (for the recipe's 64 envs: 2 envs get the kit's rule)
        assert meta["settings"]["hyperparams"] == {k: v for k, v in recipe.items() if k not in sized}
    else:
        assert meta["gamma"] == 0.99 and meta["settings"]["hyperparams"] == {}


def test_brake_train_direct_defaults_are_the_recipe_and_flags_override_it():
    """brake train --action-mode direct (PPO, v1, no --config) takes ppo_direct.yml's steps and
    hyperparameters; an explicit flag wins; another algorithm, env or a --config gets none of it."""
    from train.agent_config import load_config
    from train.cli.train import _apply_config, build_parser, default_timesteps

    recipe = load_config("ppo_direct")

    def settle(*argv):
        args = build_parser().parse_args(["--out", "unused", *argv])
        return args, _apply_config(args)

    args, hyper = settle("--action-mode", "direct")
    assert default_timesteps(args) == recipe.timesteps and args.gamma == recipe.hyperparams["gamma"]
    assert hyper == {k: v for k, v in recipe.hyperparams.items() if k != "gamma"} and args.n_envs == recipe.n_envs
    assert recipe.lock_min_speed == 1.5 and args.lock_min_speed == 1.5  # (its training lock criterion too)
    args, hyper = settle("--action-mode", "direct", "--gamma", "0.98", "--n-envs", "8", "--lock-min-speed", "3")
    assert args.gamma == 0.98 and args.n_envs == 8 and hyper["learning_rate"] == "lin_1e-4"
    assert args.lock_min_speed == 3.0
    assert "n_steps" not in hyper and "batch_size" not in hyper  # (sized for 64 envs: train's rule for 8)
    for argv in (("--action-mode", "direct", "--algo", "SAC"), ("--action-mode", "direct", "--env", "v0"), ()):
        args, hyper = settle(*argv)
        assert hyper == {} and args.gamma == 0.99 and default_timesteps(args) == 1_000_000
        assert args.lock_min_speed is None


def test_brake_train_rejects_an_unknown_vec(tmp_path, capsys):
    with pytest.raises(SystemExit):
        train_main(["--timesteps", "64", "--vec", "subproc", "--out", str(tmp_path)])
    assert "invalid choice" in capsys.readouterr().err


@pytest.mark.sb3
def test_brake_train_normalize_saves_and_applies_obs_statistics(tmp_path):
    from train.policies import load_policy

    out = tmp_path / "agent"
    args = ["--timesteps", "256", "--n-envs", "2", "--out", str(out), "--normalize", "--scenarios", "light/dry_asphalt"]
    args += ["--action-mode", "direct"]
    assert train_main([*args, "--no-progress"]) == 0
    assert (out / "vecnormalize.pkl").exists()
    act = load_policy(str(out / "model.zip"))
    assert act.action_mode == "direct" and act.normalization_file == out / "vecnormalize.pkl"
    assert act.env == "v1" and act.env_kwargs == {"history": 4}  # brake-train's default env, from model.json
    o = np.tile(np.array([1.0, 1.0, 0.0, 0.0, -1.0], np.float32), 4)
    assert not np.array_equal(act.normalize(o), o)
    assert act(o).shape == (1,)


def test_brake_life_modes_fly_one_life_and_a_monte_carlo(tmp_path, capsys):
    """``brake life one`` and ``brake life monte-carlo K``: the two jobs of brake-lifetime, each
    with its own options, ``--policy`` in both; the resume hint names the mode."""
    from train.cli import main as brake

    one = tmp_path / "one.json"
    argv = ["life", "one", "--policy", "pid-env", "--max-landings", "2", "--json", str(one), "--no-progress"]
    assert brake(argv) == 0
    assert json.loads(one.read_text())["landings_flown"] == 2
    mc = tmp_path / "mc.json"
    argv = ["life", "monte-carlo", "1", "--policy", "pid-env", "--max-landings", "2", "--processes", "1",
            "--lives", str(tmp_path / "mc.jsonl"), "--json", str(mc), "--no-progress"]  # fmt: skip
    assert brake(argv) == 0
    doc = json.loads(mc.read_text())
    assert doc["k"] == 1 and doc["policy"]["policy"] == "pid-env"
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        brake(argv)  # the log holds that run: --resume it or --overwrite
    assert e.value.code == 2 and "--resume it, or pass --overwrite" in capsys.readouterr().err
