"""What a demanding first user trips over: flags silently dropped, values accepted without a word,
tracebacks where one line belongs, outputs that fail after the work, missing extras found late,
help that says a default twice. Each case failed on the main before the fix."""

from __future__ import annotations

import errno
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ONE = ["--scenarios", "light/dry_asphalt", "--wear", "0", "--no-progress"]


def _brake(argv: list[str], capsys) -> tuple[int, list[str], str]:
    """``brake ARGV`` in this process: (exit code, stderr lines, stdout)."""
    from train.cli import main

    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    cap = capsys.readouterr()
    return rc, [x for x in cap.err.strip().splitlines() if "%|" not in x], cap.out


def _one_line(rc, err, *words):
    assert rc == 2, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for w in words:
        assert w in err[0], err


POLICIES = """
import numpy as np

class ResetFails:
    def reset(self):
        raise RuntimeError("no state to clear")
    def __call__(self, obs):
        return np.zeros((len(obs), 1))

class MaskResetFails:
    def reset(self, mask):
        raise KeyError("lane")
    def __call__(self, obs):
        return np.zeros((len(obs), 1))

def complex_actions(obs):
    return np.zeros((len(obs), 1)) + 0.5j

def string_actions(obs):
    return [["0.5"]] * len(obs)

def bool_actions(obs):
    return np.ones((len(obs), 1), bool)

def nan_actions(obs):
    return np.full((len(obs), 1), np.nan)
"""


@pytest.fixture
def pols(tmp_path):
    f = tmp_path / "hostile_policies.py"
    f.write_text(POLICIES)
    return f


# ---- 4. accepted without a word -----------------------------------------------------------------


@pytest.mark.parametrize("attr,words", [("complex_actions", "complex"), ("string_actions", "<U"),
                                        ("bool_actions", "bool")])  # fmt: skip
def test_non_real_actions_are_refused(pols, attr, words, capsys):
    rc, err, _ = _brake(["eval", "--policy", f"{pols}:{attr}", *ONE], capsys)
    _one_line(rc, err, attr, words, "want real numbers")


def test_batch_contract_refuses_complex_and_strings_directly():
    from train.policies.external import checked_batch

    obs = np.zeros((3, 8), np.float32)
    for out in (np.zeros((3, 1), complex), np.array([["1"]] * 3), [[object()]] * 3):
        with pytest.raises(ValueError, match="want real numbers"):
            checked_batch("p", lambda o, out=out: out)(obs)
    assert checked_batch("p", lambda o: [[1]] * 3)(obs).dtype == np.float32  # integers are numbers


@pytest.mark.parametrize("spec", ["", " ", "pressure_bias:bias=1e5+", "+wheel_bias:bias=1"])
def test_an_empty_fault_is_refused_not_flown_nominal(spec, capsys):
    rc, err, _ = _brake(["life", "one", "--fault", spec], capsys)
    _one_line(rc, err, "empty fault spec")


def test_a_fault_after_the_last_landing_is_refused_or_said(capsys):
    fault = "pressure_bias:bias=1e5,onset_landing=9"
    rc, err, _ = _brake(["life", "one", "--policy", "zero", "--max-landings", "3", "--fault", fault], capsys)
    _one_line(rc, err, "onset_landing 9", "--max-landings 3", "never act")
    # within the cap but after the life's end (the PID's life ends at its wear-out): said on stderr
    from train.cli import life

    class F:
        label, onset_landing = "pressure_bias", 5000

    class FS:
        faults = (F(),)

    life._warn_idle_faults(FS(), [{"life_landings": 299}])
    err = capsys.readouterr().err
    assert "onset_landing 5000 is after the end of the life (landing 299): the fault never acted" in err
    life._warn_idle_faults(FS(), [{"life_landings": 299}, {"landings_flown": 6000}])
    assert capsys.readouterr().err == ""


@pytest.mark.parametrize("meta,words", [({"history": 0}, "history"), ({"history": True}, "history"),
                                        ({"health_obs": "yes"}, "health_obs"), ({"health_obs": 1}, "health_obs"),
                                        ({"current_rise_rate": -5}, "current_rise_rate")])  # fmt: skip
def test_a_torchscript_sidecar_gets_the_zip_metadata_checks(tmp_path, meta, words, capsys):
    import torch

    from brake_env.env import AircraftBrakeEnv

    dim = AircraftBrakeEnv().observation_space.shape[0]
    path = tmp_path / "pol.pt"
    torch.jit.save(torch.jit.trace(torch.nn.Linear(dim, 1), torch.zeros(1, dim)), str(path))
    (tmp_path / "pol.pt.json").write_text(json.dumps(meta))
    rc, err, _ = _brake(["eval", "--policy", str(path), *ONE], capsys)
    _one_line(rc, err, "pol.pt.json", words)


# ---- 6./7. a policy's hook raising: one line in every command that flies it ----------------------


@pytest.mark.parametrize("attr", ["ResetFails", "MaskResetFails"])
@pytest.mark.parametrize(
    "cmd",
    [["eval", *ONE], ["life", "one", "--max-landings", "2", "--no-progress"],
     ["life", "monte-carlo", "1", "--max-landings", "2", "--no-progress", "--processes", "1"],
     ["render"], ["dataset", "--landings", "2", "--n-envs", "2", "--out", "brake/hook-v0", "--no-progress"]],
    ids=["eval", "life-one", "monte-carlo", "render", "dataset"],
)  # fmt: skip
def test_a_failing_reset_hook_is_one_line(pols, attr, cmd, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    if cmd[0] == "dataset":
        pytest.importorskip("minari")
        cmd = [*cmd, "--root", str(tmp_path / "ds")]
    if cmd[:2] == ["life", "monte-carlo"]:
        cmd = [*cmd, "--json", str(tmp_path / "mc.json")]
    rc, err, _ = _brake([*cmd, "--policy", f"{pols}:{attr}"], capsys)
    _one_line(rc, err, "its reset hook failed")


# ---- 8. outputs that cannot be written ----------------------------------------------------------


@pytest.mark.parametrize(
    "argv",
    [["eval", "--policy", "pid", "--json", "/proc/x.json"], ["eval", "--policy", "pid", "--video", "/proc/x.mp4"],
     ["life", "one", "--json", "/proc/x.json"], ["life", "monte-carlo", "2", "--json", "/proc/x.json"],
     ["render", "--out", "/proc/x.png"], ["benchmark", "--agent", "pid", "--quick", "--out", "/proc/b"],
     ["train", "--out", "/proc/t"], ["speed", "--json", "/proc/s.json"]],
    ids=lambda a: "-".join(a[:2]),
)  # fmt: skip
def test_an_output_in_a_folder_that_cannot_hold_it_fails_first(argv, capsys):
    if not Path("/proc").is_dir():
        pytest.skip("no /proc")
    rc, err, _ = _brake(argv, capsys)
    _one_line(rc, err, "/proc", "cannot create a file")


def test_a_read_only_folder_is_found_by_the_probe(tmp_path):
    """Root passes every permission bit: only creating a file tells (here a folder where a file
    stands in the way of the path)."""
    from brake_env.files import check_writable, check_writable_dir

    (tmp_path / "afile").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        check_writable(tmp_path / "afile" / "out.json")
    assert check_writable(tmp_path / "new" / "deeper" / "out.json") == tmp_path / "new" / "deeper" / "out.json"
    assert not (tmp_path / "new").exists()  # (nothing created)
    assert check_writable_dir(tmp_path / "run") == tmp_path / "run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # (the probes removed)


def test_a_disk_full_after_the_work_is_one_line_naming_what_was_kept(tmp_path, monkeypatch, capsys):
    import brake_env.files as F

    real = F.os.replace
    js, csv = tmp_path / "e.json", tmp_path / "e.csv"

    def full(src, dst):
        if str(dst) == str(js):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(F.os, "replace", full)
    rc, err, _ = _brake(["eval", "--policy", "pid", *ONE, "--csv", str(csv), "--json", str(js)], capsys)
    _one_line(rc, err, str(js), "No space left on device", "the work stopped")
    assert not js.exists()
    assert (str(csv) in err[0]) == csv.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


# ---- 9. missing extras: named before any work ----------------------------------------------------


@pytest.mark.parametrize(
    "argv,module,extra",
    [(["benchmark", "--agent", "pid", "--quick"], "rliable", "benchmark"),
     (["dataset", "--landings", "2", "--out", "brake/x-v0"], "minari", "dataset"),
     (["sweep", "--agent", "ppo_direct", "--param", "gamma=uniform(0.9,0.99)", "--samples", "1"], "optuna", "tune"),
     (["life", "monte-carlo", "2", "--backend", "ray"], "ray", "ray"),
     (["train", "--timesteps", "64", "--tensorboard", "TB"], "tensorboard", "train")],
    ids=lambda a: a if isinstance(a, str) else a[0],
)  # fmt: skip
def test_a_missing_extra_is_named_before_any_work(argv, module, extra, tmp_path, monkeypatch, capsys):
    import train.protocol

    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, module, None)  # (import module: ImportError, as where it is not installed)

    def no_work(*a, **k):
        raise AssertionError("the work started")

    monkeypatch.setattr(train.protocol, "run_benchmark", no_work)
    monkeypatch.setattr("train.cli.benchmark.run_benchmark", no_work)
    out = ["--out", str(tmp_path / "o")] if argv[0] in ("benchmark", "sweep", "train") else []
    if argv[0] == "dataset":
        out = ["--root", str(tmp_path / "ds")]
    if argv[0] == "train":
        argv = [a if a != "TB" else str(tmp_path / "tb") for a in argv]
    rc, err, _ = _brake([*argv, *out], capsys)
    _one_line(rc, err, module, f"aircraft-brake-gym[{extra}]")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


# ---- 2. --quick and explicit flags --------------------------------------------------------------


@pytest.mark.parametrize(
    "extra,want",
    [([], {"seeds": 2, "episodes": 1, "wear": (0.0,), "timesteps": 2048, "lifetime_landings": 3}),
     (["--wear", "0.5", "--episodes", "3", "--lifetime-landings", "40", "--seeds", "5"],
      {"seeds": 5, "episodes": 3, "wear": (0.5,), "timesteps": 2048, "lifetime_landings": 40}),
     (["--timesteps", "4096", "--episodes", "1"], {"seeds": 2, "episodes": 1, "timesteps": 4096})],
)  # fmt: skip
def test_quick_keeps_the_flags_given_beside_it(extra, want, tmp_path, monkeypatch, capsys):
    seen = {}

    class Stop(Exception):
        pass

    def capture(agent, seeds, out, log=None, **kw):
        seen.update(kw, seeds=seeds)
        raise Stop

    monkeypatch.setattr("train.cli.benchmark.run_benchmark", capture)
    with pytest.raises(Stop):
        from train.cli.benchmark import main

        main(["--agent", "ppo_direct", "--quick", "--out", str(tmp_path / "b"), *extra])
    for k, v in want.items():
        assert tuple(seen[k]) == v if k == "wear" else seen[k] == v, (k, seen[k])


# ---- 10. the example's own command, from the repository -----------------------------------------


def test_a_module_of_the_current_folder_is_a_policy(monkeypatch):
    from train.policies import load_policy

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", ".", str(ROOT))])
    monkeypatch.delitem(sys.modules, "examples", raising=False)
    monkeypatch.delitem(sys.modules, "examples.callable_policy", raising=False)
    pol = load_policy("examples.callable_policy:PID")
    assert pol.action_mode == "direct"
    with pytest.raises(ValueError, match="No module named 'no_such_module_here'"):
        load_policy("no_such_module_here:PID")


# ---- 15. the small things -----------------------------------------------------------------------


def _parsers():
    import importlib

    from train.cli import COMMANDS, Command

    for name, cmd in COMMANDS.items():
        if isinstance(cmd, Command) and name != "life":
            yield name, importlib.import_module(cmd.target.partition(":")[0]).build_parser()
    from train.cli.life import build_parser

    yield "life one", build_parser("one")
    yield "life monte-carlo", build_parser("monte-carlo")


def test_every_default_is_shown_once():
    """No option of any command says its default in its help text and gets "(default: X)" added too."""
    n = 0
    for name, ap in _parsers():
        fmt = ap._get_formatter()
        for action in ap._actions:
            text = action.help or ""
            shown = fmt._get_help_string(action) or ""
            assert shown.lower().count("default") == text.lower().count("default") or "default" not in text.lower(), (
                name,
                action.dest,
                shown,
            )
            n += "default" in text.lower()
    assert n > 10


def test_help_defaults_once_for_a_help_that_names_its_default():
    from brake_env import cli

    ap = cli.parser("x", None)
    ap.add_argument("--n", type=int, default=8, help="lanes (default 8)")
    ap.add_argument("--m", type=int, default=3, help="m")
    ap.add_argument("--flag", action="store_true", help="a flag")
    ap.add_argument("--seed", type=int, default=0, help="seed")
    text = " ".join(ap.format_help().split())
    assert "(default 8) (default" not in text and "m (default: 3)" in text and "seed (default: 0)" in text
    assert "a flag (default" not in text


def test_a_type_error_names_its_flag_once(capsys):
    rc, err, _ = _brake(["eval", "--policy", "pid", "--wear", "2"], capsys)
    _one_line(rc, err, "argument --wear: 2.0 is outside")


@pytest.mark.parametrize("spec", ["missing.zip", "results/nothing-here", "a/b/model.zip"])
def test_a_missing_model_file_is_no_such_file(spec, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc, err, _ = _brake(["eval", "--policy", spec], capsys)
    _one_line(rc, err, spec, "no such file")


def test_the_progress_bar_ends_where_the_training_does():
    from types import SimpleNamespace

    from train.training import trained_steps

    env = SimpleNamespace(num_envs=64)
    ppo = SimpleNamespace(env=env, n_steps=64)
    assert trained_steps(ppo, 2_000_000) == 2_002_944  # the report's 2,002,944 of 2,000,000
    assert trained_steps(ppo, 4096) == 4096
    sac = SimpleNamespace(env=SimpleNamespace(num_envs=8), train_freq=SimpleNamespace(frequency=1,
                          unit=SimpleNamespace(value="step")))  # fmt: skip
    assert trained_steps(sac, 30) == 32


def test_the_help_says_what_sweep_runs():
    from train.cli import COMMANDS, usage

    assert "Optuna" in COMMANDS["sweep"].summary and "Ray Tune" in usage()


def test_example_outputs_are_ignored():
    import subprocess

    r = subprocess.run(["git", "check-ignore", "-q", "runs/cleanrl_ppo/agent.pt"], cwd=ROOT, check=False)
    if r.returncode == 128:
        pytest.skip("not a git checkout")
    assert r.returncode == 0


def test_brake_train_judges_the_model_to_use(tmp_path, capsys):
    from train.cli.train import main

    out = tmp_path / "agent"
    argv = ["--action-mode", "direct", "--timesteps", "2048", "--eval-every", "2048", "--val-landings", "4",
            "--scenarios", "light/dry_asphalt", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["model"] == str(out / "best" / "model.zip")
    assert "the model to use: " in capsys.readouterr().err
    readme = (ROOT / "README.md").read_text()
    assert "brake eval --policy results/ppo_direct/best/model.zip" in readme
    assert "--policy results/ppo_direct/model.zip" not in readme
    assert os.path.exists(out / "best" / "model.zip")


@pytest.mark.parametrize("special", ["/dev/full", "/dev/null", "fifo"])
def test_a_special_file_is_never_replaced_by_an_output(special, tmp_path, capsys):
    """``--json /dev/full`` (the classic full disk): refused before the work; an atomic write would
    otherwise rename a regular file over the device node."""
    import stat

    from brake_env.files import atomic_write_text

    path = Path(special)
    if special == "fifo":
        path = tmp_path / "fifo"
        os.mkfifo(path)
    if not path.exists():
        pytest.skip(f"no {special}")
    mode = path.stat().st_mode
    rc, err, _ = _brake(["eval", "--policy", "pid", *ONE, "--json", str(path)], capsys)
    _one_line(rc, err, str(path), "not a regular file")
    with pytest.raises(OSError, match="not a regular file"):
        atomic_write_text(path, "x")
    assert path.stat().st_mode == mode and not stat.S_ISREG(mode)


def test_an_output_through_a_link_writes_the_linked_file(tmp_path):
    from brake_env.files import atomic_write_text

    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


@pytest.mark.parametrize("script,module", [("cleanrl_ppo.py", "tensorboard"), ("rllib_ppo.py", "ray"),
                                           ("bc_from_dataset.py", "minari")])  # fmt: skip
def test_the_examples_name_their_missing_extra(script, module, tmp_path):
    import subprocess

    blocker = tmp_path / "block"
    blocker.mkdir()
    (blocker / "sitecustomize.py").write_text(
        "import sys\n"
        f"class _B:\n    def find_spec(self, name, path=None, target=None):\n"
        f"        if name.split('.')[0] == {module!r}:\n            raise ImportError('blocked: ' + name)\n"
        "sys.meta_path.insert(0, _B())\n"
    )  # (a machine without the extra)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(blocker), str(ROOT)])}
    p = subprocess.run([sys.executable, str(ROOT / "examples" / script)], env=env, cwd=tmp_path,
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert module in lines[0] and "pip install 'aircraft-brake-gym[" in lines[0]


def test_a_tensor_that_requires_grad_is_one_line():
    import torch

    from train.policies.external import checked_batch

    w = torch.ones(1, requires_grad=True)
    with pytest.raises(ValueError, match="not an array of actions"):
        checked_batch("p", lambda o: torch.zeros(len(o), 1) * w)(np.zeros((2, 8), np.float32))


@pytest.mark.parametrize(
    "doc,field",
    [("[1]", "JSON object"), ("null", "JSON object"), ('{"faults": []}', "seeds"),
     ('{"seeds": 2, "faults": []}', "empty"),
     ('{"seeds": 2, "faults": [{"fault": "x", "class": "sensor", "lives": 2, "detection_rate": -1}]}',
      "detection_rate"),
     ('{"seeds": 2, "faults": [{"fault": "x", "class": "sensor", "lives": 2, "rul_err_max": NaN}]}', "rul_err_max"),
     ('{"seeds": 2, "faults": [{"fault": 3, "class": "sensor", "lives": 2}]}', "'fault'"),
     ('{"seeds": 2, "faults": [1]}', "faults[0]")],
)  # fmt: skip
def test_faults_show_validates_its_results_file(doc, field, tmp_path, capsys):
    (tmp_path / "faults.json").write_text(doc)
    rc, err, _ = _brake(["faults", "--show", str(tmp_path)], capsys)
    _one_line(rc, err, str(tmp_path / "faults.json"), field)


def test_faults_show_prints_the_committed_study(capsys):
    rc, err, out = _brake(["faults", "--show", str(ROOT / "benchmarks" / "faults")], capsys)
    assert rc == 0 and "| accelerated_wear | brake |" in out, err


@pytest.mark.parametrize(
    "argv,words",
    [(["benchmark", "--agent", "pid", "--quick", "--no-lifetime", "--lifetime-landings", "40"], "--no-lifetime"),
     (["benchmark", "--agent", "mine", "--models", "MODELS", "--workers", "3"], "--workers"),
     (["eval", "--policy", "pid", "--algo", "PPO", *ONE], "--algo"),
     (["eval", "--policy", "examples/callable_policy.py:PID", "--algo", "SAC", *ONE], "--algo"),
     (["eval", "--policy", "pid", "--video-landings", "3", *ONE], "--video-landings needs --video")],
    ids=["no-lifetime-cap", "models-workers", "pid-algo", "callable-algo", "video-landings"],
)  # fmt: skip
def test_a_flag_that_would_be_ignored_is_refused(argv, words, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    (tmp_path / "models").mkdir()
    argv = [str(tmp_path / "models") if a == "MODELS" else a for a in argv]
    out = ["--out", str(tmp_path / "b")] if argv[0] == "benchmark" else []
    rc, err, _ = _brake([*argv, *out], capsys)
    _one_line(rc, err, words)
    assert not (tmp_path / "b").exists()


def test_resume_without_a_log_and_speed_rows_asked_for_by_name(tmp_path, monkeypatch, capsys):
    rc, err, _ = _brake(["life", "monte-carlo", "1", "--resume", "--lives", str(tmp_path / "none.jsonl")], capsys)
    _one_line(rc, err, "--resume", "no Monte Carlo log")
    rc, err, _ = _brake(["speed", "--quick", "--only", "sbx"], capsys)
    _one_line(rc, err, "--only sbx", "drop --quick")
    monkeypatch.setitem(sys.modules, "ray", None)
    rc, err, _ = _brake(["speed", "--only", "ray"], capsys)
    _one_line(rc, err, "--only ray", "aircraft-brake-gym[ray]")
