"""Any policy (issue 25, items 2 and 7): ``module:callable`` specs, TorchScript and ONNX files, the
Python ``evaluate(policy)`` entry point, and the RL Zoo / huggingface_sb3 model folders."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from train.evaluation import evaluate
from train.policies import Policy, load_policy

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "models" / "ppo_direct.zip"
NORM = ROOT / "models" / "ppo_direct.vecnormalize.pkl"
FEW = "light/dry_asphalt,medium_b/wet_concrete,heavy/snow"
ONNX_RECORD_RTOL = {"stopping_distance_m": 0.02, "life_used_pct": 0.02, "tire_life_used_pct": 0.05, "return": 0.05}
"""How far an exported ONNX policy's records may be from its SB3 model's (train.export)."""


def _module(tmp_path: Path, text: str, name: str = "mypol.py") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_callable_class_gives_the_builtin_pids_records(monkeypatch):
    """A class is instantiated; its no-argument reset() runs it one landing at a time."""
    monkeypatch.chdir(ROOT)
    monkeypatch.syspath_prepend(str(ROOT))
    ref, ref_summary = evaluate("pid")
    for spec in ("examples.callable_policy:PID", "examples/callable_policy.py:PID"):
        recs, summary = evaluate(spec)
        assert recs == ref and summary == ref_summary


def test_function_object_and_factory_give_the_same_records(tmp_path):
    path = _module(
        tmp_path,
        "import numpy as np\n"
        "def f(obs):\n    return np.tanh(obs[:, :1] - 0.5)\n"
        "class P:\n    def predict(self, obs):\n        return f(obs).ravel(), None\n"
        "def make():\n    return P()\n"
        "obj = P()\n",
    )
    ref, _ = evaluate(f"{path}:f", FEW)
    assert len(ref) == 3
    for attr in ("P", "make", "obj"):
        assert evaluate(f"{path}:{attr}", FEW)[0] == ref
    ns: dict = {}
    exec(Path(path).read_text(), ns)
    assert evaluate(ns["f"], FEW)[0] == ref  # a plain callable to the Python entry point
    pol = load_policy(f"{path}:f")
    assert isinstance(pol, Policy) and pol.act_batch is not None and pol.action_mode == "direct"
    assert evaluate(pol, FEW)[0] == ref


def test_masked_reset_is_called_with_the_lanes_that_start(tmp_path):
    path = _module(
        tmp_path,
        "import numpy as np\nMASKS = []\n"
        "class P:\n"
        "    def reset(self, mask):\n        MASKS.append(np.array(mask))\n"
        "    def __call__(self, obs):\n        return np.zeros((len(obs), 1))\n",
    )
    pol = load_policy(f"{path}:P")
    assert pol.act_batch is not None
    recs, _ = evaluate(pol, FEW)
    import sys

    mod = next(m for m in sys.modules.values() if getattr(m, "__file__", None) == path)
    assert mod.MASKS[0].tolist() == [True, True, True]
    assert all(m.any() for m in mod.MASKS)
    assert recs == evaluate(f"{ROOT / 'examples' / 'callable_policy.py'}:half_brake", FEW)[0]


def test_action_mode_and_env_attributes(tmp_path):
    path = _module(
        tmp_path,
        "import numpy as np\naction_mode = 'slip'\nenv = 'v0'\ndef f(obs):\n    return np.zeros(len(obs))\n",
    )
    pol = load_policy(f"{path}:f")
    assert (pol.action_mode, pol.env) == ("slip", "v0")
    with pytest.raises(ValueError, match="action_mode 'direct' given, but the policy declares 'slip'"):
        load_policy(f"{path}:f", action_mode="direct")


@pytest.mark.parametrize(
    "body, spec_attr, message",
    [
        ("", "nope", "has no attribute 'nope'"),
        ("x = 3\n", "x", "neither callable"),
        (
            "import numpy as np\ndef f(o):\n    return np.zeros((len(o), 2))\n",
            "f",
            r"shape \(3, 2\) for 3 observations; want \(3, 1\)",
        ),
        ("import numpy as np\ndef f(o):\n    return np.full(len(o), np.nan)\n", "f", "non-finite"),
        ("def f(o):\n    return 'x'\n", "f", "not an array of actions"),
        ("def f(o):\n    raise KeyError('k')\n", "f", "failed on a batch of 3: KeyError"),
        ("raise RuntimeError('boom')\n", "f", "cannot import .*RuntimeError: boom"),
        ("import numpy as np\naction_mode = 'fast'\ndef f(o):\n    return np.zeros(len(o))\n", "f", "action_mode"),
    ],
    ids=["missing", "not-callable", "shape", "nan", "not-array", "raises", "import", "action-mode"],
)
def test_bad_callables_give_one_line_errors(tmp_path, body, spec_attr, message):
    spec = f"{_module(tmp_path, body)}:{spec_attr}"
    with pytest.raises(ValueError, match=message) as info:
        evaluate(spec, FEW)
    assert str(info.value).startswith(f"policy {spec!r}: ") and "\n" not in str(info.value)


def test_cli_reports_a_bad_module_in_one_line(capsys):
    from train.cli.eval import main

    with pytest.raises(SystemExit) as info:
        main(["--policy", "no_such_module_xyz:policy", "--no-progress"])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "error: policy 'no_such_module_xyz:policy': cannot import no_such_module_xyz" in err


@pytest.mark.sb3
def test_callable_wrapping_the_sb3_model_gives_its_records(tmp_path):
    path = _module(
        tmp_path,
        "import numpy as np\nfrom train.policies import load_policy\n"
        f"_P = load_policy({str(MODEL)!r})\n"
        "def policy(obs):\n    return _P.act_batch(obs, np.zeros(len(obs), bool))\n",
    )
    assert evaluate(f"{path}:policy", FEW)[0] == evaluate(str(MODEL), FEW)[0]


@pytest.mark.sb3
def test_exported_torchscript_and_onnx_act_like_the_sb3_model(tmp_path):
    """TorchScript: the same records, bit for bit. ONNX: actions within float32 rounding (< 1e-6;
    PyTorch's tanh is MKL's, which no ONNX graph reproduces), which the closed loop amplifies:
    the records agree within the tolerance train.export states, not bit for bit."""
    pytest.importorskip("onnxruntime")
    from train.export import export_policy

    ts = export_policy(MODEL, tmp_path / "ppo.pt")
    ox = export_policy(MODEL, tmp_path / "ppo.onnx")
    assert (tmp_path / "ppo.pt.json").is_file() and (tmp_path / "ppo.onnx.json").is_file()
    ref, ref_summary = evaluate(str(MODEL), FEW)
    assert evaluate(str(ts), FEW) == (ref, ref_summary)
    sb3, onnx_pol = load_policy(str(MODEL)), load_policy(str(ox))
    assert (onnx_pol.action_mode, onnx_pol.env, onnx_pol.env_kwargs) == ("direct", "v1", sb3.env_kwargs)
    e = sb3.make_env()
    obs = [e.reset(seed=0)[0]]
    for _ in range(200):
        obs.append(e.step(sb3.act(obs[-1]))[0])
    x = np.array(obs, np.float32)
    a = sb3.act_batch(x, np.zeros(len(x), bool))
    np.testing.assert_allclose(onnx_pol.act_batch(x, None), a, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(load_policy(str(ts)).act_batch(x, None), a)
    (tmp_path / "ppo.pt.json").write_text('{"action_mode": "residual", "env": "v0"}')
    assert (load_policy(str(ts)).action_mode, load_policy(str(ts)).env) == ("residual", "v0")
    recs, _ = evaluate(str(ox), FEW)
    assert [r["scenario"] for r in recs] == [r["scenario"] for r in ref]
    for r, o in zip(ref, recs, strict=True):
        assert (o["stopped"], o["locked"]) == (r["stopped"], r["locked"]), r["scenario"]
        for key, rtol in ONNX_RECORD_RTOL.items():
            assert o[key] == pytest.approx(r[key], rel=rtol), (r["scenario"], key)


def test_onnx_tanh_is_within_one_ulp_of_torchs():
    """The exported tanh is float64's rounded to float32 (ONNX Runtime's float32 Tanh is up to
    ~100 ulp from PyTorch's): within 1 ulp of torch.tanh over the activations' range."""
    pytest.importorskip("onnxruntime")
    import onnxruntime as ort
    import torch as th

    from train.export import _onnx_model

    one = [(th.nn.functional.linear, (th.ones(1, 1), th.zeros(1))), (th.tanh, ())]
    inf = np.float32([np.inf])
    model = _onnx_model(one, None, (-inf, inf))
    sess = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    rng = np.random.default_rng(0)
    grid = np.arange(1, np.float32(9.5).view(np.int32), 4099, dtype=np.int32).view(np.float32)  # (no 0: +0 + -0)
    x = np.concatenate([grid, -grid, rng.uniform(-10, 10, 200_000).astype(np.float32)])
    got = sess.run(None, {"obs": x[:, None]})[0][:, 0]
    want = th.tanh(th.from_numpy(x)).numpy()
    ulp = np.abs(got.view(np.int32).astype(np.int64) - want.view(np.int32))
    assert ulp.max() <= 1


def test_torchscript_and_onnx_file_errors(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="cannot load as ONNX"):
        load_policy(str(bad))
    with pytest.raises(ValueError, match="no such file"):
        load_policy(str(tmp_path / "missing.pt"))
    with pytest.raises(ValueError, match="--vecnormalize applies to SB3 models"):
        load_policy(str(bad), vecnormalize=NORM)


def _copy_model(dst: Path, name: str, meta: bool = True) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    z = dst / f"{name}.zip"
    shutil.copy(MODEL, z)
    if meta:
        shutil.copy(MODEL.with_suffix(".json"), z.with_suffix(".json"))
    return z


@pytest.mark.sb3
def test_huggingface_sb3_folder_and_vec_normalize_pkl(tmp_path):
    repo = tmp_path / "ppo-AircraftBrake-v1"
    _copy_model(repo, "ppo-AircraftBrake-v1", meta=False)
    shutil.copy(NORM, repo / "vec_normalize.pkl")
    (repo / "config.json").write_text("{}")
    with pytest.raises(ValueError, match="give its algorithm and action mode"):
        load_policy(str(repo))  # no RL Zoo config.yml: the action mode is not known
    (repo / "config.yml").write_text("!!python/object/apply:collections.OrderedDict\n- - - policy\n    - MlpPolicy\n")
    pol = load_policy(str(repo))  # algo and env from the name, direct: no env_wrapper in config.yml
    assert pol.normalization_file == repo / "vec_normalize.pkl"
    assert (pol.env, type(pol.model).__name__) == ("v1", "PPO")
    ref = load_policy(str(MODEL))
    x = np.stack([ref.make_env().reset(seed=s)[0] for s in range(4)])
    np.testing.assert_array_equal(pol.act_batch(x, np.ones(4, bool)), ref.act_batch(x, np.ones(4, bool)))
    shutil.copy(NORM, repo / "vecnormalize.pkl")
    with pytest.raises(ValueError, match="two normalization files"):
        load_policy(str(repo))


@pytest.mark.sb3
def test_rl_zoo_run_folder(tmp_path):
    run = tmp_path / "ppo" / "brake_env-AircraftBrake-v1_2"
    _copy_model(run, "brake_env-AircraftBrake-v1", meta=False)
    _copy_model(run, "best_model", meta=False)
    _copy_model(run, "rl_model_1000_steps", meta=False)
    (run / "brake_env-AircraftBrake-v1").mkdir()
    shutil.copy(NORM, run / "brake_env-AircraftBrake-v1" / "vecnormalize.pkl")
    (run / "brake_env-AircraftBrake-v1" / "config.yml").write_text("- - policy\n  - MlpPolicy\n")
    pol = load_policy(str(run))
    assert Path(pol.name).name == "brake_env-AircraftBrake-v1.zip"
    assert (pol.action_mode, pol.env) == ("direct", "v1")
    assert pol.normalization_file == run / "brake_env-AircraftBrake-v1" / "vecnormalize.pkl"
    (run / "brake_env-AircraftBrake-v1" / "config.yml").write_text(
        "- - env_wrapper\n  - baselines.wrappers.SlipReferenceWrapper\n"
    )
    with pytest.raises(ValueError, match="the v1 slip mode env gives"):  # a direct model in a slip run
        load_policy(str(run))
    shutil.copy(ROOT / "models" / "ppo_slip.zip", run / "brake_env-AircraftBrake-v1.zip")
    shutil.copy(ROOT / "models" / "ppo_slip.vecnormalize.pkl", run / "brake_env-AircraftBrake-v1" / "vecnormalize.pkl")
    assert load_policy(str(run)).action_mode == "slip"  # the config's env_wrapper


@pytest.mark.sb3
def test_rl_zoo_config_env_kwargs_shape_the_env_the_model_is_judged_in(tmp_path):
    """A run's config.yml (RL Zoo's OrderedDict dump) sets the rise-rate limit and the history the
    model was trained with: the loaded policy flies with them; a bad value is refused."""
    run = tmp_path / "ppo" / "brake_env-AircraftBrake-v1_1"
    _copy_model(run, "brake_env-AircraftBrake-v1", meta=False)
    (run / "brake_env-AircraftBrake-v1").mkdir()
    shutil.copy(NORM, run / "brake_env-AircraftBrake-v1" / "vecnormalize.pkl")
    cfg = run / "brake_env-AircraftBrake-v1" / "config.yml"
    cfg.write_text(
        "!!python/object/apply:collections.OrderedDict\n- - - env_kwargs\n    - current_rise_rate: 0.05\n"
        "      history: 4\n      wear_pricing: remaining\n  - - policy\n    - MlpPolicy\n"
        "  - - policy_kwargs\n    - activation_fn: !!python/name:torch.nn.modules.activation.Tanh ''\n"
    )
    pol = load_policy(str(run))
    assert pol.env_kwargs == {"history": 4, "current_rise_rate": 0.05}  # (the reward option: training only)
    assert pol.make_env().unwrapped.sim.current_rise_rate == 0.05
    cfg.write_text("- - env_kwargs\n  - current_rise_rate: -1\n")
    with pytest.raises(ValueError, match="config.yml: env_kwargs .*current_rise_rate"):
        load_policy(str(run))
    cfg.write_text("- - env_kwargs\n  - history: 0\n")
    with pytest.raises(ValueError, match="history must be an integer"):
        load_policy(str(run))


def test_folder_without_a_clear_model(tmp_path):
    (tmp_path / "a.zip").write_bytes(b"")
    (tmp_path / "b.zip").write_bytes(b"")
    with pytest.raises(ValueError, match="cannot tell which model"):
        load_policy(str(tmp_path))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"cannot tell which model to load \(.zip files: none\)"):
        load_policy(str(tmp_path / "empty"))


@pytest.mark.sb3
def test_brake_eval_module_callable_writes_the_sb3_models_records(tmp_path):
    """The acceptance check on the command line: ``brake eval --policy file.py:callable`` and the model."""
    import json

    from train.cli.eval import main

    path = _module(
        tmp_path,
        "import numpy as np\nfrom train.policies import load_policy\n"
        f"_P = load_policy({str(MODEL)!r})\n"
        "def policy(obs):\n    return _P.act_batch(obs, np.zeros(len(obs), bool))\n",
    )
    out = {}
    for name, spec in (("callable", f"{path}:policy"), ("sb3", str(MODEL))):
        out[name] = tmp_path / f"{name}.json"
        assert main(["--policy", spec, "--scenarios", FEW, "--no-progress", "--json", str(out[name])]) == 0
    docs = {k: json.loads(p.read_text()) for k, p in out.items()}
    assert docs["callable"]["records"] == docs["sb3"]["records"]
    assert docs["callable"]["summary"] == docs["sb3"]["summary"]
