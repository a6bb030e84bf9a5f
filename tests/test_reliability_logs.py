"""Logs, results and resumes (issue 21, items 7-13): the standard onset on every fault of a
combination, run folders of one configuration, one writer per log, validated log lines, flags that
are honoured or refused, and Ctrl-C messages that say what was kept. Each test fails before the fix."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys

import pytest
from life_cli import life_main as lifetime_main

from brake_env import files
from brake_env.files import Field, JsonLinesLog, LogBusyError, log_lock
from train import fault_study as fault_table
from train.cli.benchmark import main as bench_main
from train.cli.faults import main as faults_main
from train.cli.train import main as train_main


def _run(fn, argv, capsys) -> tuple[int, list[str]]:
    """(exit code, stderr lines) of a CLI main, whether it returns or exits."""
    capsys.readouterr()
    try:
        code = fn(argv)
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr().err.strip().splitlines()


# ---- 7. brake-faults: the standard onset on every fault of A+B ------------------------------------


@pytest.mark.parametrize(
    "name, onset, end",
    [
        ("pressure_bias:bias=1e5+speed_bias:bias=1", 41, 50),
        ("wheel_gain:gain=1.1+pressure_bias:bias=-3e5+speed_noise", 41, 50),
        ("pressure_bias:bias=2e5+pressure_loss:loss=0.2", 41, 50),  # sensor with actuator: one scenario
        ("mu_step:change=-0.2+mu_ramp", 51, None),
    ],
)
def test_every_fault_of_a_combination_gets_the_standard_scenario(name, onset, end):
    from brake_env.faults import parse_faults

    fs = parse_faults(fault_table.fault_spec(name)).faults
    assert len(fs) == len(name.split("+"))
    assert [(f.onset_landing, f.end_landing) for f in fs] == [(onset, end)] * len(fs)


def test_a_combination_of_other_scenarios_or_own_onsets_is_refused(tmp_path, capsys):
    for bad in ("pressure_bias:bias=1e5+mu_step", "pressure_bias:bias=1e5,onset_landing=3",
                "speed_bias:bias=1+wheel_bias:end_landing=70"):  # fmt: skip
        code, err = _run(faults_main, ["--seeds", "1", "--fault", bad, "--out", str(tmp_path / "f")], capsys)
        assert code == 2 and len(err) == 1 and "error:" in err[0], (bad, err)
    assert not (tmp_path / "f" / "lives.jsonl").exists()


def test_a_combined_sensor_fault_counts_no_false_alarm_before_its_onset():
    # pressure_bias acted from landing 1 before the fix: every landing before the onset flagged
    life = fault_table._life(("pressure_bias:bias=1e5+speed_bias:bias=1", 0, 52))
    assert life["landings_before_onset"] == 40 and life["false_alarms_before_onset"] == 0
    assert life["detected"] and life["delay"] == 0


# ---- fast stand-ins for the lives of brake-faults (the bookkeeping, not the flight) ----------------


def _fake_life(name: str, seed: int, window_end: int) -> dict:
    from brake_env.faults import fault_class

    short = name != "nominal" and fault_class(name.split(":")[0].split("+")[0]) in ("sensor", "actuator", "runway")
    n = window_end if short else 120
    r = {"flag": [False] * n, "sensor_fault": [False] * n, "suspected": [""] * n, "valid": [True] * n,
         "rul_err_max": 0.01, "c_e_est": [1.0] * n, "mu_b_est": [0.4] * n, "tested": [False] * n,
         "worn_out": not short}  # fmt: skip
    if short:
        for k in range(40, 50):
            r["sensor_fault"][k] = True
    return fault_table._row(name, seed, r)


@pytest.fixture
def fake_flights(monkeypatch):
    """brake-faults with lives made up at once; ``calls`` counts them; ``stop_after`` raises Ctrl-C."""
    import train.montecarlo as lt

    state = {"calls": 0, "stop_after": None}

    def imap_lives(one, chunk, todo, lanes, backend, processes, address):
        for name, seed, end in todo:
            if state["stop_after"] is not None and state["calls"] >= state["stop_after"]:
                raise KeyboardInterrupt
            state["calls"] += 1
            yield [_fake_life(name, seed, end)]

    monkeypatch.setattr(lt, "imap_lives", imap_lives)
    return state


OUTPUTS = ("faults.json", "faults.csv", "faults.md", "roc.csv", "faults.png", "roc.png")


def _faults(out, *extra) -> list[str]:
    return ["--seeds", "2", "--out", str(out), "--no-progress", *extra]


# ---- 8. brake-faults: one configuration per folder, outputs of one run -----------------------------


def test_brake_faults_refuses_another_fault_list_instead_of_discarding_lives(tmp_path, capsys, fake_flights):
    out = tmp_path / "f"
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias,wheel_stuck"), capsys)[0] == 0
    log = (out / "lives.jsonl").read_bytes()
    assert len(log.splitlines()) == 1 + 3 * 2
    for other in (["--faults", "pressure_bias"], ["--fault", "pressure_bias:bias=-5e5"],
                  ["--faults", "pressure_bias,wheel_stuck", "--window-end", "70"]):  # fmt: skip
        code, err = _run(faults_main, _faults(out, *other), capsys)
        assert code == 2 and len(err) == 1 and "--overwrite" in err[0], err
        assert (out / "lives.jsonl").read_bytes() == log
    # the same configuration resumes (nothing flown again), more seeds fly the new lives only
    fake_flights["calls"] = 0
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias,wheel_stuck"), capsys)[0] == 0
    assert fake_flights["calls"] == 0
    assert _run(faults_main, [*_faults(out, "--faults", "pressure_bias,wheel_stuck"), "--seeds", "3"], capsys)[0] == 0
    assert fake_flights["calls"] == 3 and len((out / "lives.jsonl").read_text().splitlines()) == 1 + 3 * 3
    # --overwrite replaces the run
    assert _run(faults_main, _faults(out, "--faults", "speed_bias", "--overwrite"), capsys)[0] == 0
    doc = json.loads((out / "faults.json").read_text())
    assert [r["fault"] for r in doc["faults"]] == ["nominal", "speed_bias"]
    assert len((out / "lives.jsonl").read_text().splitlines()) == 1 + 2 * 2


def test_an_interrupted_run_leaves_no_output_of_the_run_before(tmp_path, capsys, fake_flights):
    out = tmp_path / "f"
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)[0] == 0
    assert all((out / n).is_file() for n in OUTPUTS)
    fake_flights["stop_after"] = fake_flights["calls"] + 1
    code, err = _run(faults_main, _faults(out, "--faults", "wheel_stuck", "--overwrite"), capsys)
    assert code == 130 and len(err) == 1
    header = JsonLinesLog(out / "lives.jsonl").read()[0]
    assert list(header["specs"]) == ["nominal", "wheel_stuck"]
    assert not any((out / n).exists() for n in OUTPUTS)  # run A's faults.json, faults.png: gone
    # the hint resumes run B (without --overwrite, which would start it again)
    cmd = err[0].split("continue with: ")[1]
    assert "--overwrite" not in cmd and "wheel_stuck" in cmd
    fake_flights["stop_after"] = None
    assert cmd.startswith("brake faults ")
    assert _run(faults_main, shlex.split(cmd)[2:], capsys)[0] == 0
    assert [r["fault"] for r in json.loads((out / "faults.json").read_text())["faults"]] == ["nominal", "wheel_stuck"]


def test_results_without_their_log_are_not_silently_replaced(tmp_path, capsys, fake_flights):
    out = tmp_path / "f"
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)[0] == 0
    (out / "lives.jsonl").unlink()
    before = (out / "faults.json").read_bytes()
    code, err = _run(faults_main, _faults(out, "--faults", "speed_bias"), capsys)
    assert code == 2 and "--overwrite" in err[0] and (out / "faults.json").read_bytes() == before
    (out / "faults.png").unlink()  # (results of this configuration, e.g. committed ones: the run makes them again)
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)[0] == 0
    assert all((out / n).is_file() for n in OUTPUTS)


# ---- 9. brake-benchmark: --out of another agent's run ----------------------------------------------


def _ppo_run_in(out):
    """What `brake-benchmark --agent ppo_direct --quick --out OUT` leaves (its logs and a model folder)."""
    out.mkdir(parents=True)
    specs = {str(s): str(out / f"seed{s}" / "model.zip") for s in range(2)}
    head = {"agent": "ppo_direct", "episodes": 1, "wear": [0.0], "scenarios": "all", "policies": specs}
    (out / "records.jsonl").write_text(json.dumps({"header": head}) + "\n")
    (out / "benchmark.json").write_text(json.dumps({"agent": "ppo_direct", "episodes": 1, "wear": [0.0]}))
    (out / "summary.md").write_text("**ppo_direct**\n")
    (out / "seed0").mkdir()
    (out / "seed0" / "model.json").write_text(json.dumps({"algo": "PPO", "status": "complete"}))
    (out / "seed0" / "model.zip").write_bytes(b"PK")


@pytest.mark.parametrize("agent", ["pid", "pid-adaptive"])
def test_benchmark_refuses_a_folder_of_another_agent(tmp_path, capsys, agent):
    out = tmp_path / "q"
    _ppo_run_in(out)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    code, err = _run(bench_main, ["--agent", agent, "--quick", "--out", str(out)], capsys)
    assert code == 2 and len(err) == 1 and "--overwrite" in err[0] and "ppo_direct" in err[0], err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


@pytest.mark.slow
def test_benchmark_overwrite_replaces_the_run_and_more_seeds_extend_it(tmp_path, capsys):
    out = tmp_path / "q"
    _ppo_run_in(out)
    assert _run(bench_main, ["--agent", "pid", "--quick", "--seeds", "1", "--out", str(out), "--overwrite"],
                capsys)[0] == 0  # fmt: skip
    assert not (out / "seed0").exists() and json.loads((out / "benchmark.json").read_text())["agent"] == "pid"
    first = JsonLinesLog(out / "records.jsonl").read()[1]
    code, err = _run(bench_main, ["--agent", "pid", "--out", str(out)], capsys)  # other episodes and wears
    assert code == 2 and "--overwrite" in err[0]
    assert _run(bench_main, ["--agent", "pid", "--quick", "--out", str(out), "--no-lifetime"], capsys)[0] == 0
    header, rows = JsonLinesLog(out / "records.jsonl").read()
    assert sorted(header["policies"]) == ["0", "1"] and rows[0] == first[0] and len(rows) == 2
    assert not (out / "lifetimes.csv").exists()  # (this run flew no lives: no table of an earlier one)


# ---- 10. one writer per log --------------------------------------------------------------------------


def test_log_lock_refuses_a_second_writer_naming_the_first(tmp_path):
    log = tmp_path / "mc.jsonl"
    with log_lock(log) as lock:
        assert lock == tmp_path / "mc.jsonl.lock" and lock.read_text().strip() == str(os.getpid())
        with pytest.raises(LogBusyError, match=rf"mc.jsonl is being written by another process \(pid {os.getpid()}\)"):
            with JsonLinesLog(log).lock():
                pass
    assert not (tmp_path / "mc.jsonl.lock").exists()
    with log_lock(log):  # released: the next run takes it
        pass


def test_a_lock_of_a_killed_writer_is_free(tmp_path):
    code = "import sys, os; from brake_env.files import log_lock; l = log_lock(sys.argv[1]); l.__enter__(); os._exit(0)"
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "x.jsonl")], check=True, env={**os.environ})
    assert (tmp_path / "x.jsonl.lock").exists()  # (left behind by the killed process, its lock released)
    with log_lock(tmp_path / "x.jsonl"):
        pass


def _held_by_another_process(path):
    """A child process holding the lock of ``path`` until its stdin closes."""
    code = ("import sys; from brake_env.files import log_lock\n"
            "with log_lock(sys.argv[1]):\n    print('held', flush=True); sys.stdin.read()")  # fmt: skip
    p = subprocess.Popen([sys.executable, "-c", code, str(path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         text=True, env={**os.environ})  # fmt: skip
    assert p.stdout.readline().strip() == "held"
    return p


@pytest.mark.parametrize(
    "tool", ["monte-carlo", "monte-carlo-plain", "monte-carlo-resume", "faults", "benchmark", "train", "train-resume"]
)
def test_a_second_writer_gets_one_line_and_changes_nothing(tool, tmp_path, capsys):
    log = tmp_path / "mc.lives.jsonl"
    log.write_text('{"header": {"kind": "brake-lifetime monte carlo"}}\n')
    (tmp_path / "mc.lives.jsonl.spool").mkdir()
    (tmp_path / "mc.lives.jsonl.spool" / "nominal-0.jsonl").write_text('{"header": {}}\n')
    fn, argv, held = {
        "monte-carlo": (lifetime_main, ["--monte-carlo", "2", "--lives", str(log), "--overwrite"], log),
        "monte-carlo-resume": (lifetime_main, ["--monte-carlo", "2", "--lives", str(log), "--resume"], log),
        "monte-carlo-plain": (lifetime_main, ["--monte-carlo", "2", "--lives", str(log)], log),
        "train-resume": (train_main, ["--resume", "--out", str(tmp_path / "a")], tmp_path / "a" / "checkpoint"),
        "faults": (faults_main, ["--seeds", "1", "--faults", "pressure_bias", "--out", str(tmp_path)],
                   tmp_path / "lives.jsonl"),
        "benchmark": (bench_main, ["--agent", "pid", "--quick", "--out", str(tmp_path)], tmp_path / "records.jsonl"),
        "train": (train_main, ["--timesteps", "64", "--out", str(tmp_path / "a")], tmp_path / "a" / "checkpoint"),
    }[tool]  # fmt: skip
    holder = _held_by_another_process(held)

    def snapshot():
        return sorted((f, f.read_bytes() if f.is_file() else None) for f in tmp_path.rglob("*") if "lock" not in f.name)

    before = snapshot()
    try:
        code, err = _run(fn, argv if fn is bench_main else [*argv, "--no-progress"], capsys)
        after = snapshot()
    finally:
        holder.stdin.close()
        holder.wait()
    assert code == 2 and len(err) == 1, err
    assert f"is being written by another process (pid {holder.pid})" in err[0]
    assert after == before


# ---- 11. validated log lines -------------------------------------------------------------------------


SCHEMA = {"seed": Field("int", low=0), "n": Field("int", low=1), "x": Field("number", required=False, nullable=True)}


@pytest.mark.parametrize(
    "lines, where, why",
    [
        (['{"foo": 1}'], 2, "missing 'seed'"),
        (['{"seed": 0, "n": 3}', '{"header": {"k": 2}}'], 3, "second header"),
        (['{"seed": null, "n": 3}'], 2, "'seed' must be an integer >= 0, got null"),
        (['{"seed": 0, "n": 3}', '{"seed": 1, "n": 3}', '{"seed": 0, "n": 4}'], 4, "(first on line 2)"),
        (['{"seed": 0, "n": -5}'], 2, "'n' must be an integer >= 1, got -5"),
        (['{"seed": 0, "n": 3, "x": NaN}'], 2, "x is not a finite number"),
        (['{"seed": 0, "n": 3, "y": [1, Infinity]}'], 2, "y[1] is not a finite number"),
        (['{"seed": true, "n": 3}'], 2, "'seed' must be an integer"),
        (["[1, 2]"], 2, "not a JSON object"),
        (['{"seed": 0, "n": 3, "x": "1"}'], 2, "'x' must be a number"),
    ],
)
def test_log_lines_are_validated_naming_the_line(tmp_path, lines, where, why):
    log = tmp_path / "a.jsonl"
    log.write_text("\n".join(['{"header": {"k": 1}}', *lines]) + "\n")
    with pytest.raises(ValueError) as e:
        JsonLinesLog(log).read(SCHEMA, key=lambda r: r["seed"])
    assert str(e.value).startswith(f"{log}:{where}: ") and why in str(e.value), str(e.value)


def _short_mc(tmp_path):
    log = tmp_path / "mc.jsonl"
    argv = ["--monte-carlo", "1", "--policy", "pid-env", "--max-landings", "2", "--lives", str(log), "--no-progress"]
    assert lifetime_main(argv) == 0
    return log, argv


def _j(x: dict, **kw) -> str:
    return json.dumps({**x, **kw})


@pytest.mark.parametrize(
    "edit, why",
    [
        (lambda h, a, b: [h, a, '{"foo": 1}'], "missing 'profile'"),
        (lambda h, a, b: [h, a, h, b], "second header"),
        (lambda h, a, b: [h, a, _j(json.loads(b), seed=None)], "'seed'"),
        (lambda h, a, b: [h, a, b, a], "again (first on line 2)"),
        (lambda h, a, b: [h, a, _j(json.loads(b), life_landings=-5)], "'life_landings'"),
        (lambda h, a, b: [h, a, _j(json.loads(b), rul_err_max=float("nan"))], "rul_err_max"),
        (lambda h, a, b: [h, a, _j(json.loads(b), group="other")], "group 'other'"),
        (lambda h, a, b: [h, a, _j(json.loads(b), false_alarms="2")], "'false_alarms'"),
        (lambda h, a, b: [h, a, _j(json.loads(b), flags=[0])], "'flags'"),
        (lambda h, a, b: [h, a, _j(json.loads(b), first_flag=2)], "'first_flag'"),
    ],
)
def test_a_bad_monte_carlo_log_line_is_named_not_a_traceback(tmp_path, capsys, edit, why):
    log, argv = _short_mc(tmp_path)
    h, a, b = log.read_text().splitlines()
    log.write_text("\n".join(edit(h, a, b)) + "\n")
    code, err = _run(lifetime_main, [*argv, "--resume"], capsys)
    assert code == 2 and len(err) == 1 and f"{log}:" in err[0] and why in err[0], err


def test_a_bad_line_of_the_spool_is_named_too(tmp_path, capsys):
    log, argv = _short_mc(tmp_path)
    h, a, b = log.read_text().splitlines()
    log.write_text(h + "\n")
    spool = tmp_path / "mc.jsonl.spool"
    spool.mkdir()
    (spool / "nominal-0.jsonl").write_text('{"header": {}}\n' + _j(json.loads(a), seed=-1) + "\n")
    code, err = _run(lifetime_main, [*argv, "--resume"], capsys)
    assert code == 2 and f"{spool / 'nominal-0.jsonl'}:2:" in err[0] and "'seed'" in err[0], err


def test_a_bad_fault_table_log_line_is_named(tmp_path, capsys, fake_flights):
    out = tmp_path / "f"
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)[0] == 0
    lines = (out / "lives.jsonl").read_text().splitlines()
    for bad, why in (('{"foo": 1}', "missing 'fault'"), (lines[2], "again"), (lines[0], "second header"),
                     (lines[2].replace('"seed": 1', '"seed": null'), "'seed'"),
                     (lines[2].replace('"fault": "nominal"', '"fault": "speed_bias"'), "speed_bias")):  # fmt: skip
        (out / "lives.jsonl").write_text("\n".join([*lines, bad]) + "\n")
        code, err = _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)
        assert code == 2 and len(err) == 1 and f"lives.jsonl:{len(lines) + 1}:" in err[0] and why in err[0], err
    assert _run(faults_main, _faults(out, "--faults", "pressure_bias", "--overwrite"), capsys)[0] == 0  # replaced
    assert len(JsonLinesLog(out / "lives.jsonl").read()[1]) == 4


def test_a_bad_benchmark_log_line_is_named(tmp_path, capsys):
    out = tmp_path / "q"
    out.mkdir()
    head = {"agent": "pid", "episodes": 1, "wear": [0.0], "scenarios": "all", "policies": {"0": "pid", "1": "pid"}}
    good = {"scenario": "light/ice", "family": "ice", "wear_fraction": 0.0, "seed": 0, "stopped": True,
            "locked": False, "stopping_distance_m": 900.0, "stopping_time_s": 30.0, "time_above_high_slip_s": 0.0,
            "life_used_pct": 0.3, "tire_life_used_pct": 0.5, "return": -1.0}  # fmt: skip
    for bad, why in (({"seed": 0, "records": [{"foo": 1}]}, "records[0]: missing 'scenario'"),
                     ({"seed": 0, "records": [{**good, "wear_fraction": 0.5}]}, "wear_fraction 0.5"),
                     ({"seed": 0, "records": [{**good, "seed": 1}]}, "of seed 1"),
                     ({"seed": 7, "records": [good]}, "seed 7")):  # fmt: skip
        (out / "records.jsonl").write_text(json.dumps({"header": head}) + "\n" + json.dumps(bad) + "\n")
        code, err = _run(bench_main, ["--agent", "pid", "--quick", "--out", str(out)], capsys)
        assert code == 2 and len(err) == 1 and "records.jsonl:2:" in err[0] and why in err[0], err


# ---- 12. flags honoured or refused ------------------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["--monte-carlo", "2", "--seed", "5"],
        ["--monte-carlo", "2", "--profile", "faulty"],
        ["--monte-carlo", "2", "--seed", "0"],
        ["--monte-carlo", "2", "--resume", "--seed", "3"],
        ["--monte-carlo", "2", "--plot", "{tmp}/p.png"],
        ["--monte-carlo", "2", "--csv", "{tmp}/p.csv"],
        ["--resume"],
        ["--overwrite", "--seed", "2"],
        ["--lives", "{tmp}/l.jsonl"],
        ["--markdown", "{tmp}/l.md"],
        ["--max-landings", "5"],
        ["--monte-carlo", "2", "--max-landings", "5"],
    ],
)
def test_brake_lifetime_refuses_flags_it_would_ignore(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    code, err = _run(lifetime_main, [*argv, "--no-progress"], capsys)
    assert code == 2 and len(err) == 1 and "error:" in err[0], err
    assert list(tmp_path.iterdir()) == []


SETTINGS = {"algo": "PPO", "timesteps": 4096, "n_envs": 2, "seed": 3, "action_mode": "direct", "wear_weight": None,
            "vec_env": "batched", "gamma": 0.99, "normalize": True, "checkpoint_every": 128, "tensorboard": None,
            "env": "v1", "history": None, "split": None, "hyperparams": {}, "eval_every": 0, "health_obs": False,
            "brake_age": None}  # fmt: skip


@pytest.mark.parametrize(
    "flags",
    [
        ["--algo", "SAC"],
        ["--action-mode", "slip"],
        ["--timesteps", "1024"],
        ["--n-envs", "8"],
        ["--seed", "0"],
        ["--env", "v0"],
        ["--config", "ppo_direct"],
        ["--gamma", "0.95"],
        ["--no-normalize"],
        ["--wear-weight", "0.5"],
        ["--history", "2"],
        ["--split", "paper32"],
        ["--health-obs"],
        ["--overwrite"],
    ],
)
def test_brake_train_resume_refuses_contradicting_flags(tmp_path, capsys, flags):
    ck = tmp_path / "tr1" / "checkpoint"
    ck.mkdir(parents=True)
    (ck / "model.json").write_text(json.dumps({"status": "checkpoint", "num_timesteps": 512, "settings": SETTINGS}))
    code, err = _run(train_main, ["--resume", "--out", str(tmp_path / "tr1"), *flags, "--no-progress"], capsys)
    assert code == 2 and len(err) == 1 and "error:" in err[0], err
    assert flags[0].lstrip("-").split("-")[-1] in err[0] or "exclude" in err[0], err
    assert sorted(p.name for p in ck.iterdir()) == ["model.json"]


@pytest.mark.sb3
def test_ctrl_c_hint_of_brake_train_is_a_command_that_resumes(tmp_path, monkeypatch, capsys):
    import signal

    from stable_baselines3.common.callbacks import BaseCallback

    import train.training as ta

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 256:
                signal.raise_signal(signal.SIGINT)
            return True

    monkeypatch.setattr(ta, "_progress_callback", lambda total: CtrlC())
    out = tmp_path / "tr1"
    argv = ["--timesteps", "512", "--n-envs", "2", "--action-mode", "direct", "--scenarios", "light/ice", "--out",
            str(out), "--checkpoint-every", "0", "--eval-every", "0"]  # fmt: skip
    code, err = _run(train_main, argv, capsys)
    assert code == 130 and len(err) == 1, err
    cmd = shlex.split(err[0].split("continue with: ")[1])
    assert cmd[:2] == ["brake", "train"] and "--resume" in cmd
    monkeypatch.undo()
    code, err = _run(train_main, [*cmd[2:], "--seed", "1", "--no-progress"], capsys)  # contradicts: refused
    assert code == 2 and "--seed" in err[0]
    assert _run(train_main, [*cmd[2:], "--timesteps", "768", "--no-progress"], capsys)[0] == 0  # raises the target
    meta = json.loads((out / "model.json").read_text())
    assert meta["status"] == "complete" and meta["num_timesteps"] >= 768 and meta["timesteps"] == 768


# ---- 13. Ctrl-C says what was kept ------------------------------------------------------------------


def test_ctrl_c_after_the_json_was_written_says_so(tmp_path, monkeypatch, capsys):
    import train.cli.life as lt  # (the command calls it)

    def ctrl_c(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(lt, "plot_lifetime", ctrl_c)
    j, c, p = tmp_path / "l.json", tmp_path / "l.csv", tmp_path / "l.png"
    argv = ["--policy", "pid-env", "--max-landings", "2", "--json", str(j), "--csv", str(c), "--plot", str(p)]
    code, err = _run(lifetime_main, [*argv, "--no-progress"], capsys)
    assert code == 130 and len(err) == 1 and "nothing was written" not in err[0], err
    assert str(j) in err[0] and str(c) in err[0] and str(p) not in err[0]
    files.forget_written()


def test_ctrl_c_before_any_write_says_nothing_was_written(tmp_path, monkeypatch, capsys):
    import train.cli.life as lt  # (the command calls it)

    def ctrl_c(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(lt, "run_policy_lifetime", ctrl_c)
    code, err = _run(lifetime_main, ["--policy", "pid-env", "--json", str(tmp_path / "l.json"), "--no-progress"],
                     capsys)  # fmt: skip
    assert code == 130 and err == ["brake life one: interrupted (nothing was written)"]


def test_ctrl_c_in_brake_faults_says_what_the_log_keeps(tmp_path, capsys, fake_flights):
    out = tmp_path / "f"
    fake_flights["stop_after"] = 3
    code, err = _run(faults_main, _faults(out, "--faults", "pressure_bias"), capsys)
    assert code == 130 and len(err) == 1 and "nothing was written" not in err[0], err
    assert f"3/4 lives saved in {out / 'lives.jsonl'}" in err[0] and "brake faults" in err[0].split("continue with")[1]
    assert len(JsonLinesLog(out / "lives.jsonl").read()[1]) == 3


def test_ctrl_c_in_brake_benchmark_says_what_was_kept(tmp_path, monkeypatch, capsys):
    import train.protocol as bm

    real = bm.evaluate_seed

    def evaluate_seed(spec, seed, *a, **k):
        if seed == 1:
            raise KeyboardInterrupt
        return real(spec, seed, *a, **k)

    monkeypatch.setattr(bm, "evaluate_seed", evaluate_seed)
    out = tmp_path / "q"
    code, err = _run(bench_main, ["--agent", "pid", "--quick", "--out", str(out)], capsys)
    err = [e for e in err if "brake benchmark: evaluating" not in e]  # (the progress lines)
    assert code == 130 and len(err) == 1 and "nothing was written" not in err[0], err
    assert "1 seeds evaluated" in err[0] and "continue with: brake benchmark --agent pid --quick" in err[0]
    assert len(JsonLinesLog(out / "records.jsonl").read()[1]) == 1


def test_ctrl_c_in_a_monte_carlo_names_the_resume_command(tmp_path, monkeypatch, capsys):
    import train.montecarlo as lt

    real = lt._mc_summary
    seen = []

    def summary(label, r):
        if len(seen) == 2:
            raise KeyboardInterrupt
        seen.append(label)
        return real(label, r)

    monkeypatch.setattr(lt, "_mc_summary", summary)
    log = tmp_path / "mc.jsonl"
    argv = ["--monte-carlo", "2", "--policy", "pid-env", "--max-landings", "2", "--lives", str(log), "--processes",
            "1", "--lanes", "1", "--json", str(tmp_path / "mc.json"), "--overwrite", "--no-progress"]  # fmt: skip
    monkeypatch.setattr(lt, "imap_lives", lambda one, chunk, todo, *a: ([one(t)] for t in todo))
    code, err = _run(lifetime_main, argv, capsys)
    assert code == 130 and len(err) == 1, err
    assert f"2/4 lives saved in {log}" in err[0] and f"{tmp_path / 'mc.json'} not written" in err[0]
    cmd = shlex.split(err[0].split("continue with: ")[1])
    assert "--resume" in cmd and "--overwrite" not in cmd
    monkeypatch.undo()
    from train.cli import main as brake

    assert cmd[:3] == ["brake", "life", "monte-carlo"]
    assert _run(brake, cmd[1:], capsys)[0] == 0
    assert len(json.loads((tmp_path / "mc.json").read_text())["lives"]) == 4
