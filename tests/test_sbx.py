"""SBX's JAX algorithms (``--algo sbx-sac``, ``sbx-tqc``, ``sbx-crossq``, ``sbx-ppo``; the [sbx] extra).

The trainings run in a child process: jax beside a local Ray instance in one process crashes (an
xdist worker runs the Ray tests too)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

TINY = """brake_env/AircraftBrake-v1:
  n_envs: 4
  n_timesteps: 192
  policy: 'MlpPolicy'
  normalize: true
  buffer_size: 1000
  batch_size: 16
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[8])"
"""

CHILD = """
import json, sys
from pathlib import Path
import numpy as np
from train.policies import load_policy
from train.evaluation import evaluate
from train.export import export_policy
from train.training import train_config

out = {}
for cfg in sys.argv[1:]:
    folder = Path(cfg).with_suffix("")
    model = train_config(cfg, 0, str(folder), None)
    meta = json.loads(Path(model).with_suffix(".json").read_text())
    pol = load_policy(model, algo=meta["algo"].lower().replace("-", "_"))  # another spelling: the same algorithm
    obs = np.zeros((3, *pol.make_env().observation_space.shape), np.float32)
    a1, a2 = pol.act_batch(obs, np.ones(3, bool)), pol.model.predict(pol.normalize(obs), deterministic=True)[0]
    try:
        export_policy(model, folder / "actor.onnx")
        export = "exported"
    except ValueError as exc:
        export = str(exc)
    runs = [json.dumps(evaluate(model, "light/dry_asphalt", 0)[0]) for _ in range(2)]
    out[folder.name] = {"algo": meta["algo"], "status": meta["status"], "steps": meta["num_timesteps"],
                        "module": type(pol.model).__module__,
                        "normalized": pol.normalization_file is not None,
                        "batch_is_predict": bool(np.array_equal(a1, a2)), "landings": len(json.loads(runs[0])),
                        "same": runs[0] == runs[1], "export": export}
import shutil
bare = Path(sys.argv[1]).parent / "bare"  # models without model.json, loaded with the other family's --algo
bare.mkdir()
shutil.copy(Path(sys.argv[1]).with_suffix("") / "model.zip", bare / "sbx.zip")
shutil.copy(Path(__ROOT__) / "models" / "ppo_direct.zip", bare / "sb3.zip")
for name, algo in (("sbx.zip", "SAC"), ("sb3.zip", "sbx-sac")):
    try:
        load_policy(str(bare / name), algo=algo, action_mode="direct")
        out[name] = "loaded"
    except ValueError as exc:
        out[name] = str(exc)
print(json.dumps(out))
"""


@pytest.mark.sb3
def test_sbx_sac_tqc_crossq_train_save_load_and_fly_deterministically(tmp_path):
    """Each trains on the batched adapter from a config named ``sbx_<algo>_...``, is saved with
    model.json, loads through the kit's loader (VecNormalize statistics found) and flies one landing
    the same twice; its batched actions are its own deterministic ``predict``'s; exporting it
    (a PyTorch-only path) is a clear error, and so is loading an SBX model as SB3's or the other way
    round. The trainings stop before ``learning_starts`` (compiling SBX's updates would cost 3 s
    each of the CI's budget; the kit's part, from the config to the loaded policy, is the same;
    ``brake speed --only sbx`` runs the updates)."""
    from tests.subproc import child_env

    cfgs = []
    for name in ("sbx_sac_tiny", "sbx_tqc_tiny", "sbx_crossq_tiny"):
        (tmp_path / f"{name}.yml").write_text(TINY)
        cfgs.append(str(tmp_path / f"{name}.yml"))
    # XLA's cheapest compilation (the trainings are tiny: compiling is most of their time)
    env = child_env(XLA_FLAGS="--xla_backend_optimization_level=0 --xla_llvm_disable_expensive_passes=true")
    child = CHILD.replace("__ROOT__", repr(str(Path(__file__).resolve().parents[1])))
    r = subprocess.run([sys.executable, "-c", child, *cfgs], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    assert "an SBX model? give its --algo" in got.pop("sbx.zip")  # (SB3's own error says nothing of it)
    assert "an SB3 model, not SBX-SAC" in got.pop("sb3.zip")
    want = {"sbx_sac_tiny": "SBX-SAC", "sbx_tqc_tiny": "SBX-TQC", "sbx_crossq_tiny": "SBX-CROSSQ"}
    assert {k: v["algo"] for k, v in got.items()} == want
    for name, g in got.items():
        assert g["status"] == "complete" and g["steps"] == 192, (name, g)
        assert g["module"].startswith("sbx.") and g["normalized"] and g["batch_is_predict"], (name, g)
        assert g["landings"] == 1 and g["same"], (name, g)
        assert "an SBX (JAX) model cannot be exported" in g["export"], g["export"]


def test_algo_names_any_case_and_separator_in_cli_configs_and_registry():
    from train.agent_config import load_config
    from train.algos import OFF_POLICY_ALGOS, SB3_ALGOS, canonical_algo, policy_name
    from train.cli.train import build_parser

    ap = build_parser()
    for spelled, name in (("sbx-sac", "SBX-SAC"), ("sbx_tqc", "SBX-TQC"), ("SBX_CrossQ", "SBX-CROSSQ"),
                          ("Sbx-Ppo", "SBX-PPO"), ("ppo", "PPO"), ("recurrentppo", "RECURRENTPPO")):  # fmt: skip
        assert ap.parse_args(["--algo", spelled]).algo == name == canonical_algo(spelled)
        assert name in SB3_ALGOS and policy_name(spelled) == policy_name(name)
    assert {"SBX-SAC", "SBX-TQC", "SBX-CROSSQ"} <= set(OFF_POLICY_ALGOS) and "SBX-PPO" not in OFF_POLICY_ALGOS
    with pytest.raises(SystemExit):
        ap.parse_args(["--algo", "sbx-dqn"])
    shipped = {n: load_config(n).algo for n in ("sbx_sac_direct", "sbx_tqc_direct", "sbx_crossq_direct")}
    assert shipped == {"sbx_sac_direct": "SBX-SAC", "sbx_tqc_direct": "SBX-TQC", "sbx_crossq_direct": "SBX-CROSSQ"}
    assert "tau" not in load_config("sbx_crossq_direct").hyperparams  # (CrossQ has no target network)
    sac, tqc = load_config("sac_direct"), load_config("sbx_tqc_direct")
    assert (sac.n_envs, sac.timesteps, sac.hyperparams) == (tqc.n_envs, tqc.timesteps, tqc.hyperparams)
    # the off-policy recipe (trial o1, benchmarks/tuning/sbx_sac_direct): the tuning's config, at 64 envs
    o1 = load_config(ROOT / "benchmarks" / "tuning" / "sbx_sac_direct" / "configs" / "sbx_sac_o1.yml")
    sbx_sac = load_config("sbx_sac_direct")
    assert (o1.n_envs, o1.timesteps, o1.hyperparams) == (sbx_sac.n_envs, sbx_sac.timesteps, sbx_sac.hyperparams)
    assert sbx_sac.n_envs == 64 and sbx_sac.hyperparams["gamma"] == 0.995
    assert sbx_sac.hyperparams["target_entropy"] == -2


def test_missing_sbx_is_a_one_line_error_naming_the_extra(tmp_path, monkeypatch, capsys):
    from train.algos import algo_class
    from train.cli.train import main

    monkeypatch.setitem(sys.modules, "sbx", None)  # (import sbx raises ImportError)
    for name in ("sbx-sac", "SBX_TQC", "sbx-crossq", "sbx_ppo"):
        with pytest.raises(ValueError, match=r"needs SBX .*pip install 'aircraft-brake-gym\[sbx\]'"):
            algo_class(name)
    argv = ["--algo", "sbx_sac", "--action-mode", "direct", "--timesteps", "64", "--n-envs", "2", "--no-progress"]
    with pytest.raises(SystemExit) as e:
        main([*argv, "--out", str(tmp_path / "a")])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error: SBX-SAC needs SBX" in err[0] and "aircraft-brake-gym[sbx]" in err[0], err
    assert not (tmp_path / "a" / "model.zip").exists() and not (tmp_path / "a" / "checkpoint" / "model.json").exists()


def test_sbx_model_metadata_is_read_in_any_spelling(tmp_path, monkeypatch):
    """A model.json naming an SBX algorithm in another spelling is that algorithm; another --algo
    contradicts it."""
    import types

    from train.policies import load_policy

    monkeypatch.setitem(sys.modules, "sbx", types.SimpleNamespace(SAC=None))  # (no jax in this process)

    folder = tmp_path / "m"
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"PK\x05\x06" + bytes(18))  # an empty zip: never loaded
    meta = {"algo": "sbx_sac", "action_mode": "direct", "normalize": False, "env": "v1"}
    (folder / "model.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="--algo SAC contradicts the model's metadata"):
        load_policy(str(folder / "model.zip"), algo="SAC")
    with pytest.raises(ValueError, match="not an SB3 model"):
        load_policy(str(folder / "model.zip"), algo="SBX-SAC")
    assert Path(folder / "model.zip").is_file()
