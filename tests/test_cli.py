import json

import pytest

from train.evaluate import main as eval_main
from train.train_agent import main as train_main


def test_brake_eval_pid_all_scenarios(tmp_path, capsys):
    out, csv = tmp_path / "pid.json", tmp_path / "pid.csv"
    assert (
        eval_main(
            [
                "--policy",
                "pid",
                "--scenarios",
                "all",
                "--seed",
                "0",
                "--json",
                str(out),
                "--csv",
                str(csv),
                "--no-progress",
            ]
        )
        == 0
    )
    data = json.loads(out.read_text())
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
    table = capsys.readouterr().out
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


def test_brake_train_smoke(tmp_path, capsys):
    out = tmp_path / "agent"
    assert (
        train_main(
            [
                "--timesteps",
                "256",
                "--n-envs",
                "2",
                "--out",
                str(out),
                "--scenarios",
                "light/dry_asphalt",
                "--no-progress",
            ]
        )
        == 0
    )
    assert (out / "model.zip").exists()
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["pid"]["summary"]["n_stopped"] == 1
    assert "PPO (residual)" in capsys.readouterr().out
