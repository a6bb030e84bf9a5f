"""``brake benchmark --agent NAME --models DIR``: externally trained seeds through the protocol, and its
rliable figures (issue 25)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from train.cli.benchmark import main
from train.protocol import model_sources, run_benchmark

ROOT = Path(__file__).resolve().parents[1]
TWO = "light/dry_asphalt,heavy/wet_asphalt"
PNG = b"\x89PNG\r\n\x1a\n"


def _policy(path: Path, current: float) -> Path:
    """A stateless ``seed<k>.py`` policy: the servo current ``current`` on every lane."""
    path.write_text(f"import numpy as np\n\n\ndef policy(obs):\n    return np.full((len(obs), 1), {current})\n")
    return path


def _run(models: Path, out: Path, **kw) -> dict:
    kw = {"episodes": 1, "wear": (0.0,), "scenarios": TWO, "lifetime": False, "reps": 50, "pi_reps": 20, **kw}
    return run_benchmark("ext", None, out, log=lambda m: None, models=models, **kw)


def test_models_dir_gets_the_protocol_records_its_sources_and_resumes(tmp_path):
    models = tmp_path / "models"
    models.mkdir()
    _policy(models / "seed0.py", 0.2)
    _policy(models / "seed3.py", -0.2)
    (models / "README.md").write_text("behaviour-cloned seeds\n")
    out = models  # (the results beside the policies: nothing of them is touched)
    doc = _run(models, out, lifetime=True, lifetime_landings=1)
    assert doc["agent"] == "ext" and doc["seeds"] == [0, 3] and len(doc["scenarios"]) == 2
    assert doc["eval_seeds"] == {0: [100_000], 3: [100_300]}
    src = doc["models"]["sources"][3]
    sha = hashlib.sha256((models / "seed3.py").read_bytes()).hexdigest()
    assert src["spec"] == f"{models / 'seed3.py'}:policy" and src["sha256"] == sha and src["files"] == {"seed3.py": sha}
    assert [p["sha256"] for p in doc["per_seed"]][1] == sha and len(doc["lifetimes"]) == 2
    assert doc["models"]["dir"] == str(models) and 0 <= doc["probability_of_improvement_over_pid"]["return"]["p"] <= 1
    for name in ("aggregates.png", "profile.png", "improvement.png", "pareto.png", "families.png"):
        assert (out / name).read_bytes()[:8] == PNG, name
    saved = json.loads((out / "benchmark.json").read_text())
    assert saved["models"]["sources"]["3"]["sha256"] == sha
    # a seed's policy changed: another run, refused before any work (unless --overwrite)
    logs = {n: (out / n).read_bytes() for n in ("records.jsonl", "pid_records.jsonl", "lifetimes.jsonl")}
    _policy(models / "seed3.py", 0.5)
    with pytest.raises(ValueError, match=r"another configuration's benchmark run .*seed 3's policy seed3.py sha256"):
        _run(models, out, lifetime=True, lifetime_landings=1)
    assert {n: (out / n).read_bytes() for n in logs} == logs
    # the folder as it was, and a new seed: the run resumes, only the new seed is evaluated and flown
    _policy(models / "seed3.py", -0.2)
    _policy(models / "seed1.py", 0.0)
    again = _run(models, out, lifetime=True, lifetime_landings=1)
    assert again["seeds"] == [0, 1, 3] and len(again["lifetimes"]) == 3
    lines = {n: (out / n).read_text().splitlines() for n in logs}
    for n, old in logs.items():
        assert lines[n][1:3] == old.decode().splitlines()[1:3] and len(lines[n]) == 4, n  # (header + 3 seeds)
    same = [json.dumps(p, sort_keys=True) for p in doc["per_seed"]]
    assert [json.dumps(p, sort_keys=True) for p in again["per_seed"] if p["seed"] != 1] == same


@pytest.mark.parametrize(
    "names, message",
    [
        ((), "no policies in it"),
        (("best.zip",), r"cannot read the seed from 'best.zip'"),
        (("seedA.onnx",), r"cannot read the seed from 'seedA.onnx'"),
        (("seed1.h5",), r"seed1.h5 is not a policy file"),
        (("seed1.py", "seed01.pt"), "two policies of seed 1: seed01.pt and seed1.py"),
        (("seed2.onnx", "seed2/"), "two policies of seed 2"),
    ],
    ids=["empty", "unparsable", "unparsable-seed", "suffix", "duplicate", "file-and-folder"],
)
def test_bad_models_dirs_are_one_line_errors(tmp_path, names, message):
    for n in names:
        (tmp_path / n).mkdir() if n.endswith("/") else (tmp_path / n).write_bytes(b"")
    (tmp_path / "seed0.json").write_text("{}")  # (a sidecar is not a policy)
    with pytest.raises(ValueError, match=message) as info:
        model_sources(tmp_path)
    assert str(info.value).startswith(f"--models {tmp_path}: ") and "\n" not in str(info.value)


def test_policies_of_other_spaces_or_that_fail_are_refused(tmp_path):
    _policy(tmp_path / "seed0.py", 0.0)
    (tmp_path / "seed1.py").write_text(_policy(tmp_path / "seed1.py", 0.0).read_text() + "action_mode = 'slip'\n")
    with pytest.raises(ValueError, match=r"seed1.py acts in env v1 slip mode \(observation \[\d+\]\), seed0.py in"):
        model_sources(tmp_path)
    (tmp_path / "seed1.py").write_text("def policy(obs):\n    return obs\n")  # (one action per observation)
    with pytest.raises(ValueError, match=r"seed1.py \(in env v1 direct mode\): policy .*want \(1, 1\)"):
        model_sources(tmp_path)


def test_models_cli_refuses_contradicting_flags(tmp_path, capsys):
    _policy(tmp_path / "seed0.py", 0.0)
    for args, message in (
        (["--seeds", "3"], "--seeds: nothing is trained with --models"),
        (["--timesteps", "10"], "--timesteps: nothing is trained with --models"),
        (["--agent", "pid"], "--agent pid is a classical controller"),
        (["--models", str(tmp_path / "none")], "no such folder"),
    ):
        argv = ["--agent", "ext", "--models", str(tmp_path), "--out", str(tmp_path / "o"), *args]
        with pytest.raises(SystemExit) as e:
            main(argv)
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert e.value.code == 2 and "benchmark: error: " in err and message in err, err
    assert not (tmp_path / "o" / "benchmark.json").exists()


@pytest.mark.sb3
def test_model_folders_zips_and_torchscript_are_hashed(tmp_path):
    """A seed<k>/ folder (the kit's layout), a seed<k>.zip and a seed<k>.pt with their sidecars:
    every file each reads is hashed."""
    model = ROOT / "models" / "ppo_direct"
    (tmp_path / "seed0").mkdir()
    for suffix, name in ((".zip", "model.zip"), (".json", "model.json"), (".vecnormalize.pkl", "vecnormalize.pkl")):
        shutil.copy(f"{model}{suffix}", tmp_path / "seed0" / name)
        shutil.copy(f"{model}{suffix}", tmp_path / f"seed1{suffix}")
    from train.export import export_policy

    export_policy(tmp_path / "seed1.zip", tmp_path / "seed2.pt")  # (with seed2.pt.json: its history)
    src = model_sources(tmp_path)
    assert set(src[0]["files"]) == {"seed0/model.zip", "seed0/model.json", "seed0/vecnormalize.pkl"}
    assert set(src[2]["files"]) == {"seed2.pt", "seed2.pt.json"} and src[2]["space"] == src[1]["space"]
    assert set(src[1]["files"]) == {"seed1.zip", "seed1.json", "seed1.vecnormalize.pkl"}
    zip_sha = hashlib.sha256((tmp_path / "seed1.zip").read_bytes()).hexdigest()
    assert src[1]["sha256"] == zip_sha == src[0]["files"]["seed0/model.zip"] and src[0]["sha256"] != zip_sha
    direct = {"env": "v1", "action_mode": "direct", "observation": [20]}
    assert src[0]["space"] == src[1]["space"] == {**direct, "history": 4}
    (tmp_path / "seed2.pt.json").unlink()  # (no settings: v1's default history, the same observations)
    assert model_sources(tmp_path)[2]["space"] == direct


def test_brake_life_flies_a_policy_in_the_env_brake_eval_gives_it(tmp_path):
    """run_policy_lives took every spec but a .zip for a built-in policy and forced env v0 on it:
    a policy declaring v1 (a TorchScript/ONNX file's .json, a callable's ``env``) failed, and a
    callable flew v0 while brake eval (and brake benchmark --models) evaluate it on v1."""
    import sys

    from train.policies import load_policy
    from train.policy_lifetime import run_policy_lifetime

    p = tmp_path / "lifepol.py"
    p.write_text("import numpy as np\nDIMS = []\n\n\ndef policy(obs):\n    DIMS.append(obs.shape[1])\n"
                 "    return np.zeros((len(obs), 1))\n")  # fmt: skip
    (tmp_path / "declared.py").write_text(p.read_text() + "\nenv = 'v1'\n")
    r = run_policy_lifetime(f"{tmp_path / 'declared.py'}:policy", "nominal", 0, max_landings=1)
    assert len(r["flag"]) == 1
    run_policy_lifetime(f"{p}:policy", "nominal", 0, max_landings=1)
    mod = next(m for m in list(sys.modules.values()) if getattr(m, "__file__", None) == str(p))
    want = load_policy(f"{p}:policy").make_env().observation_space.shape[0]
    assert set(mod.DIMS) == {want}
