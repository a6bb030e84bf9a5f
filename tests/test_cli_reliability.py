"""CLI reliability (issue 7): interrupted runs resume, models run in the mode they were trained in,
user errors end in one line and exit code 2 before any work."""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
import zipfile

import pytest
from life_cli import life_main as lifetime_main
from subproc import child_env

from train.cli.eval import main as eval_main
from train.cli.train import main as train_main
from train.montecarlo import monte_carlo

TINY = ["--timesteps", "256", "--n-envs", "2", "--scenarios", "light/dry_asphalt", "--no-progress"]
DIRECT = ["--action-mode", "direct"]


def _exit_code(fn, argv, capsys):
    with pytest.raises(SystemExit) as e:
        fn(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return e.value.code, err


# ---- 7. models run in their own mode and normalization ----------------------------------------


pytestmark = pytest.mark.sb3


@pytest.fixture(scope="module")
def slip_model(tmp_path_factory):
    out = tmp_path_factory.mktemp("slip") / "agent"
    assert train_main([*TINY, "--out", str(out), "--action-mode", "slip", "--normalize"]) == 0
    return out


def test_eval_runs_a_slip_model_in_slip_mode_with_its_normalization(slip_model, tmp_path):
    from train.policies import load_policy

    pol = load_policy(str(slip_model / "model.zip"))
    assert pol.action_mode == "slip" and pol.normalization_file == slip_model / "vecnormalize.pkl"
    out = tmp_path / "e.json"
    assert eval_main(["--policy", str(slip_model / "model.zip"), "--scenarios", "light/ice", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["records"][0]["scenario"] == "light/ice"


def test_contradicting_flags_are_errors(slip_model, capsys):
    model = str(slip_model / "model.zip")
    for extra in (["--action-mode", "direct"], ["--algo", "SAC"]):
        code, err = _exit_code(eval_main, ["--policy", model, "--no-progress", *extra], capsys)
        assert code == 2 and len(err) == 1 and "contradicts" in err[-1]
    code, err = _exit_code(lifetime_main, ["--policy", model, "--action-mode", "residual", "--no-progress"], capsys)
    assert code == 2 and "contradicts" in err[-1]


def test_missing_normalization_file_is_an_error_not_a_silent_identity(slip_model, tmp_path, capsys):
    d = tmp_path / "m"
    d.mkdir()
    for f in ("model.zip", "model.json"):
        shutil.copy(slip_model / f, d / f)
    code, err = _exit_code(eval_main, ["--policy", str(d / "model.zip"), "--no-progress"], capsys)
    assert code == 2 and "VecNormalize" in err[-1]
    # RL Zoo keeps it in a sub-folder named after the env
    (d / "brake_env-AircraftBrake-v0").mkdir()
    shutil.copy(slip_model / "vecnormalize.pkl", d / "brake_env-AircraftBrake-v0" / "vecnormalize.pkl")
    from train.policies import load_policy

    assert load_policy(str(d / "model.zip")).normalization_file.parent.name == "brake_env-AircraftBrake-v0"


def test_model_without_metadata_needs_its_mode(slip_model, tmp_path, capsys):
    d = tmp_path / "zoo"
    d.mkdir()
    shutil.copy(slip_model / "model.zip", d / "best_model.zip")
    code, err = _exit_code(eval_main, ["--policy", str(d / "best_model.zip"), "--no-progress"], capsys)
    assert code == 2 and "no metadata" in err[-1]
    argv = ["--policy", str(d / "best_model.zip"), "--algo", "PPO", "--action-mode", "slip", "--scenarios", "light/ice"]
    assert eval_main([*argv, "--no-progress"]) == 0


def test_retraining_without_normalization_drops_the_old_statistics(slip_model, tmp_path, capsys):
    out = tmp_path / "agent"
    shutil.copytree(slip_model, out)
    code, err = _exit_code(train_main, [*TINY, *DIRECT, "--out", str(out)], capsys)
    assert code == 2 and "--overwrite" in err[-1]
    assert train_main([*TINY, *DIRECT, "--out", str(out), "--overwrite", "--no-normalize"]) == 0
    assert not (out / "vecnormalize.pkl").exists()
    meta = json.loads((out / "model.json").read_text())
    assert meta["normalize"] is False and meta["action_mode"] == "direct"


def test_corrupt_and_foreign_models_are_clear_errors(slip_model, tmp_path, capsys):
    data = (slip_model / "model.zip").read_bytes()
    trunc = tmp_path / "trunc" / "model.zip"
    trunc.parent.mkdir()
    trunc.write_bytes(data[: len(data) // 2])
    shutil.copy(slip_model / "model.json", trunc.with_suffix(".json"))
    shutil.copy(slip_model / "vecnormalize.pkl", trunc.parent / "vecnormalize.pkl")
    foreign = tmp_path / "foreign" / "model.zip"
    foreign.parent.mkdir()
    with zipfile.ZipFile(foreign, "w") as z:
        z.writestr("hello.txt", "not a model")
    shutil.copy(slip_model / "model.json", foreign.with_suffix(".json"))
    shutil.copy(slip_model / "vecnormalize.pkl", foreign.parent / "vecnormalize.pkl")
    wrong = tmp_path / "wrong" / "model.zip"
    wrong.parent.mkdir()
    shutil.copy(slip_model / "model.zip", wrong)
    meta = json.loads((slip_model / "model.json").read_text())
    wrong.with_suffix(".json").write_text(json.dumps({**meta, "algo": "NOPE"}))
    for path in (trunc, foreign, wrong):
        code, err = _exit_code(eval_main, ["--policy", str(path), "--no-progress"], capsys)
        assert code == 2 and len(err) == 1 and "Traceback" not in "".join(err), err


# ---- 8. user errors: one line, exit 2, before the work ----------------------------------------


@pytest.mark.parametrize(
    "fn, argv",
    [
        (eval_main, ["--seed", "-1"]),
        (eval_main, ["--scenarios", ""]),
        (eval_main, ["--scenarios", "heavy/lava"]),
        (eval_main, ["--json", "{tmp}"]),
        (eval_main, ["--json", "{tmp}/afile.txt/out.json"]),
        (eval_main, ["--policy", "{tmp}/missing.zip"]),
        (lifetime_main, ["--seed", "-1"]),
        (lifetime_main, ["--monte-carlo", "2", "--processes", "-2"]),
        (lifetime_main, ["--monte-carlo", "2", "--processes", "0"]),
        (lifetime_main, ["--monte-carlo", "0"]),
        (lifetime_main, ["--csv", "{tmp}"]),
        (lifetime_main, ["--window", "0"]),
        (train_main, ["--gamma", "1.5", "--out", "{tmp}/g"]),
        (train_main, ["--gamma", "0", "--out", "{tmp}/g"]),
        (train_main, ["--timesteps", "0", "--out", "{tmp}/g"]),
        (train_main, ["--timesteps", "-5", "--out", "{tmp}/g"]),
        (train_main, ["--out", "{tmp}/afile.txt"]),
        (train_main, ["--resume", "--out", "{tmp}/nothing"]),
    ],
)
def test_user_errors_are_one_line_and_exit_2(fn, argv, tmp_path, capsys):
    (tmp_path / "afile.txt").write_text("x")
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    t0 = time.perf_counter()
    code, err = _exit_code(fn, [*argv, "--no-progress"], capsys)
    assert code == 2
    assert len(err) == 1 and "error:" in err[0], err
    assert time.perf_counter() - t0 < 5.0  # refused before the work
    assert not (tmp_path / "g" / "model.zip").exists()


# ---- 3. interrupted long runs -----------------------------------------------------------------


def test_monte_carlo_resume_gives_the_uninterrupted_result(tmp_path):
    log = tmp_path / "mc.jsonl"
    full = monte_carlo(2, processes=2, progress=False, log=log)
    lines = log.read_text().splitlines()
    assert len(lines) == 1 + 4 and json.loads(lines[0])["header"]["kind"] == "brake-lifetime monte carlo"
    log.write_text("\n".join(lines[:3]) + "\n" + lines[3][:17])  # two lives kept, the third torn mid-write
    resumed = monte_carlo(2, processes=2, progress=False, log=log, resume=True)

    def timeless(lives):
        return [{k: v for k, v in x.items() if k != "elapsed_s"} for x in lives]

    assert timeless(resumed["lives"]) == timeless(full["lives"]) and resumed["stats"] == full["stats"]
    assert len(log.read_text().splitlines()) == 5


def test_monte_carlo_log_is_not_overwritten_silently(tmp_path, capsys):
    log = tmp_path / "mc.jsonl"
    log.write_text('{"header": {"kind": "brake-lifetime monte carlo"}}\n')
    code, err = _exit_code(lifetime_main, ["--monte-carlo", "1", "--lives", str(log)], capsys)
    assert code == 2 and "--resume" in err[-1]


def _run_cli(args, **kw):
    env = child_env(PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-c", f"import sys; from {args[0]} import main; sys.exit(main())", *args[1:]],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        # a shell that started the test run in the background ignores SIGINT for its children:
        # give the CLI the default disposition, as an interactive terminal does
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        **kw,
    )


@pytest.mark.slow
def test_ctrl_c_in_monte_carlo_keeps_the_finished_lives_and_resumes(tmp_path):
    log = tmp_path / "mc.jsonl"
    # 20 lives in lockstep chunks of 2 (10 rounds of results, not two bursts of 10 as with the
    # default lanes), so that Ctrl-C after the first chunk lands mid-run even on a fast machine
    args = ["train.cli", "life", "monte-carlo", "10", "--processes", "2", "--lanes", "2", "--lives", str(log),
            "--no-progress"]  # fmt: skip
    p = _run_cli(args)
    t0 = time.time()
    while time.time() - t0 < 120:
        if log.exists() and len(log.read_text().splitlines()) >= 3:  # header + 2 lives
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--resume" in lines[0] and "Traceback" not in err
    kept = len(log.read_text().splitlines()) - 1
    assert 2 <= kept < 20
    q = _run_cli([*args, "--resume"])
    out, err = q.communicate(timeout=300)
    assert q.returncode == 0, err
    assert "| lives | 10 | 10 |" in out
    assert len(log.read_text().splitlines()) == 21


def test_ctrl_c_in_brake_train_checkpoints_and_resume_finishes(tmp_path, monkeypatch, capsys):
    from stable_baselines3.common.callbacks import BaseCallback

    import train.training as ta

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 300:
                signal.raise_signal(signal.SIGINT)
            return True

    monkeypatch.setattr(ta, "_progress_callback", lambda total: CtrlC())
    out = tmp_path / "agent"
    argv = ["--timesteps", "1024", "--n-envs", "2", "--scenarios", "light/dry_asphalt", "--out", str(out), *DIRECT]
    assert train_main([*argv, "--checkpoint-every", "128"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--resume" in err[0]
    ck = json.loads((out / "checkpoint" / "model.json").read_text())
    assert ck["status"] == "checkpoint" and 300 <= ck["num_timesteps"] < 1024
    assert not (out / "model.zip").exists()
    code, err = _exit_code(train_main, argv, capsys)  # neither resumed nor overwritten: refused
    assert code == 2 and "--resume" in err[-1]
    pkl = out / "checkpoint" / "env.pkl"
    good = pkl.read_bytes()
    for bad in (good[:1000], b"", None):  # truncated, empty, missing: one line, nothing changed
        pkl.unlink() if bad is None else pkl.write_bytes(bad)
        code, err = _exit_code(train_main, ["--resume", "--out", str(out), "--no-progress"], capsys)
        assert code == 2 and "env.pkl" in err[-1] and "--overwrite" in err[-1], err
    pkl.write_bytes(good)
    assert train_main(["--resume", "--out", str(out), "--no-progress"]) == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["status"] == "complete" and meta["num_timesteps"] >= 1024
    assert not (out / "checkpoint").exists()


def test_brake_train_periodic_checkpoint_is_loadable(tmp_path, monkeypatch):
    from stable_baselines3 import PPO

    import train.training as ta

    seen = []
    real = ta._save_model_files

    def spy(folder, model, venv, meta, off_policy, checkpoint):
        real(folder, model, venv, meta, off_policy, checkpoint)
        if checkpoint:
            seen.append(PPO.load(folder / "model.zip").num_timesteps)

    monkeypatch.setattr(ta, "_save_model_files", spy)
    out = tmp_path / "agent"
    argv = ["--timesteps", "512", "--n-envs", "2", "--scenarios", "light/dry_asphalt", "--out", str(out), *DIRECT]
    assert train_main([*argv, "--checkpoint-every", "128", "--no-progress"]) == 0
    assert len(seen) >= 2 and seen == sorted(seen)


def test_lifetime_plot_is_written_with_max_landings(tmp_path):
    png, csv = tmp_path / "l.png", tmp_path / "l.csv"
    argv = ["--policy", "pid-env", "--max-landings", "3", "--plot", str(png), "--csv", str(csv), "--no-progress"]
    assert lifetime_main(argv) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(csv.read_text().splitlines()) == 4


@pytest.mark.sb3
def test_policy_lifetime_of_a_slip_model_runs_in_slip_mode(slip_model, tmp_path):
    out = tmp_path / "life.json"
    argv = ["--policy", str(slip_model / "model.zip"), "--max-landings", "2", "--json", str(out), "--no-progress"]
    assert lifetime_main(argv) == 0
    r = json.loads(out.read_text())
    assert r["action_mode"] == "slip" and r["landings_flown"] == 2 and len(r["rul_est"]) == 2
    assert r["rul_true"][1] < r["rul_true"][0] < 1.0


def test_monte_carlo_resume_takes_the_lives_a_killed_run_spooled(tmp_path):
    import json as _json

    from train.montecarlo import monte_carlo, policy_args

    log = tmp_path / "mc.lives.jsonl"
    pol = policy_args("pid-env", max_landings=2)  # (short lives)
    mc = monte_carlo(2, 1, progress=False, log=log, policy=pol, lanes=4)
    assert not (tmp_path / "mc.lives.jsonl.spool").exists()  # (a finished run leaves no spool)
    # as a run killed mid-chunk leaves it: two lives only in its chunk's spool file, one of them marked
    header, *lines = log.read_text().splitlines()
    spooled = [_json.loads(x) for x in lines[2:]]
    spooled[0]["elapsed_s"] = -1.0
    log.write_text("\n".join([header, *lines[:2]]) + "\n")
    spool = tmp_path / "mc.lives.jsonl.spool"
    spool.mkdir()
    (spool / "faulty-0.jsonl").write_text(
        "\n".join(_json.dumps(x) for x in [{"header": {"kind": "chunk"}}, *spooled]) + "\n" + '{"torn'
    )
    again = monte_carlo(2, 1, progress=False, log=log, resume=True, policy=pol, lanes=4)
    key = (spooled[0]["group"], spooled[0]["seed"])
    got = {(x["group"], x["seed"]): x for x in again["lives"]}
    assert got[key]["elapsed_s"] == -1.0  # taken from the spool, not flown again
    assert len(log.read_text().splitlines()) == 5 and not spool.exists()
    strip = [{k: v for k, v in x.items() if k != "elapsed_s"} for x in (*mc["lives"], *again["lives"])]
    assert strip[:4] == strip[4:]


def test_brake_train_without_tensorboard_makes_no_sb3_log_folder(tmp_path, monkeypatch):
    """SB3's default logger makes a folder (``/tmp/SB3-<date>``, or ``$SB3_LOGDIR``) at every learn();
    brake train gives its model a logger without outputs unless a TensorBoard log is asked for."""
    from train.cli.train import main

    logs = tmp_path / "sb3"
    monkeypatch.setenv("SB3_LOGDIR", str(logs))
    rc = main(["--action-mode", "direct", "--timesteps", "256", "--n-envs", "4", "--eval-every", "0",
               "--checkpoint-every", "0", "--scenarios", "light/dry_asphalt", "--no-progress",
               "--out", str(tmp_path / "m")])  # fmt: skip
    assert rc == 0 and (tmp_path / "m" / "model.zip").is_file()
    assert not logs.exists()
