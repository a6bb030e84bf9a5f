"""Agent configurations: every count and schedule is checked when the file is read (issue 21, item 14)."""

from __future__ import annotations

import pickle

import pytest

from train.agent_config import MAX_N_ENVS, LinearSchedule, load_config, schedules

HEAD = "brake_env/AircraftBrake-v1:\n"


def _cfg(tmp_path, body: str, name: str = "ppo_x.yml"):
    p = tmp_path / name
    p.write_text(HEAD + body)
    return p


@pytest.mark.parametrize(
    "key, value",
    [
        ("n_timesteps", ".inf"),
        ("n_timesteps", "-.inf"),
        ("n_timesteps", ".nan"),
        ("n_timesteps", "1500.5"),
        ("n_timesteps", "true"),
        ("n_timesteps", "1e13"),
        ("n_timesteps", "0"),
        ("n_envs", "100000000"),
        ("n_envs", str(MAX_N_ENVS + 1)),
        ("n_envs", "2.7"),
        ("n_envs", "true"),
        ("n_envs", "false"),
        ("n_envs", "0"),
        ("n_envs", ".inf"),
        ("n_envs", "[4]"),
        ("n_steps", "0"),
        ("n_steps", "-5"),
        ("n_steps", "64.5"),
        ("n_steps", "true"),
        ("batch_size", "0"),
        ("batch_size", ".nan"),
        ("n_epochs", "0"),
        ("learning_rate", "0"),
        ("learning_rate", "-3.0e-4"),
        ("learning_rate", ".inf"),
        ("learning_rate", "lin_abc"),
        ("learning_rate", "lin_-1"),
        ("learning_rate", "lin_.inf"),
        ("learning_rate", "cos_3e-4"),
        ("learning_rate", "true"),
        ("clip_range", "lin_0"),
        ("clip_range", "abc"),
        ("gae_lambda", "1.5"),
    ],
)
def test_bad_value_is_a_one_line_error_naming_the_key(tmp_path, key, value):
    others = {"n_timesteps": "1000", "n_envs": "4"}
    others[key] = value
    body = "".join(f"  {k}: {v}\n" for k, v in others.items())
    with pytest.raises(ValueError, match=key) as exc:
        load_config(_cfg(tmp_path, body))
    assert "\n" not in str(exc.value)


def test_counts_are_ints_and_integral_floats_are_accepted(tmp_path):
    cfg = load_config(_cfg(tmp_path, f"  n_timesteps: !!float 6e6\n  n_envs: {MAX_N_ENVS}\n  n_steps: !!float 64\n"))
    assert cfg.timesteps == 6_000_000 and cfg.n_envs == MAX_N_ENVS
    assert cfg.hyperparams["n_steps"] == 64 and type(cfg.hyperparams["n_steps"]) is int
    assert type(cfg.timesteps) is int


def test_rl_zoo_linear_schedule_is_accepted(tmp_path):
    """``lin_3e-4`` (RL Zoo's syntax) is a linear schedule from 3e-4 to 0 over progress_remaining."""
    cfg = load_config(_cfg(tmp_path, "  n_timesteps: 1000\n  learning_rate: lin_3e-4\n  clip_range: lin_0.2\n"))
    assert cfg.hyperparams["learning_rate"] == "lin_3e-4"  # kept as written (saved settings are JSON)
    kw = schedules(cfg.hyperparams)
    lr, clip = kw["learning_rate"], kw["clip_range"]
    assert lr(1.0) == 3e-4 and lr(0.5) == 1.5e-4 and lr(0.0) == 0.0
    assert clip(1.0) == 0.2 and clip(0.25) == 0.25 * 0.2
    assert pickle.loads(pickle.dumps(lr))(0.5) == lr(0.5)
    # the same values as RL Zoo's own schedule
    rl_zoo_utils = pytest.importorskip("rl_zoo3.utils")
    ref = rl_zoo_utils.linear_schedule(3e-4)
    assert all(lr(p) == ref(p) for p in (1.0, 0.7, 0.33, 0.0))
    assert isinstance(lr, LinearSchedule)
    assert load_config(_cfg(tmp_path, "  n_timesteps: 1000\n  learning_rate: 3.0e-4\n")).hyperparams[
        "learning_rate"
    ] == pytest.approx(3e-4)


@pytest.mark.sb3
def test_linear_schedule_reaches_the_algorithm(tmp_path):
    """brake-train --config with learning_rate: lin_<float> trains (it was an AssertionError in SB3)."""
    from train.training import train

    meta = train("PPO", 128, 2, 0, tmp_path / "m", "direct", None, progress=False, normalize=False,
                 hyperparams={"n_steps": 64, "batch_size": 64, "n_epochs": 1, "learning_rate": "lin_1e-3"})  # fmt: skip
    assert meta["settings"]["hyperparams"]["learning_rate"] == "lin_1e-3"
    from stable_baselines3 import PPO

    model = PPO.load(tmp_path / "m" / "model.zip", device="cpu")
    assert model.lr_schedule(0.5) == pytest.approx(5e-4)
    with pytest.raises(ValueError, match="n_steps"):
        train("PPO", 128, 2, 0, tmp_path / "b", "direct", None, progress=False, hyperparams={"n_steps": 0})
    with pytest.raises(ValueError, match="n_envs"):
        train("PPO", 128, MAX_N_ENVS + 1, 0, tmp_path / "c", "direct", None, progress=False)


def test_brake_train_config_errors_are_usage_errors(tmp_path, capsys):
    from train.cli.train import main

    p = _cfg(tmp_path, "  n_timesteps: .inf\n", "ppo_inf.yml")
    with pytest.raises(SystemExit) as exc:
        main(["--config", str(p), "--out", str(tmp_path / "o"), "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "error:" in err and "n_timesteps" in err


def test_numpy_numbers_from_a_sweep_are_checked_alike():
    """A Tune trial's sample may be a NumPy number: the same checks, the same Python values."""
    import numpy as np

    from train.agent_config import check_count, check_hyperparams

    assert check_count("n_envs", np.int64(8)) == 8 and type(check_count("n_envs", np.int64(8))) is int
    hp = check_hyperparams("", {"n_steps": np.int32(64), "learning_rate": np.float64(3e-4), "gamma": np.float32(0.5)})
    assert hp == {"n_steps": 64, "learning_rate": 3e-4, "gamma": 0.5} and type(hp["n_steps"]) is int
    for key, bad in (("n_envs", np.bool_(True)), ("n_envs", np.float64(2.7)), ("n_steps", np.int64(0)),
                     ("learning_rate", np.float64("nan")), ("n_envs", np.int64(MAX_N_ENVS + 1))):  # fmt: skip
        with pytest.raises(ValueError, match=key):
            check_hyperparams("", {key: bad})


def test_env_kwargs_wear_pricing_reaches_the_training_and_validation_envs(tmp_path):
    from train.validation import env_kwargs

    cfg = load_config(_cfg(tmp_path, "  n_timesteps: 1000\n  env_kwargs:\n    wear_pricing: remaining\n"))
    assert cfg.wear_pricing == "remaining"
    assert env_kwargs({"wear_pricing": cfg.wear_pricing, "history": 4}) == {"wear_pricing": "remaining", "history": 4}
    with pytest.raises(ValueError, match="wear_pricing"):
        load_config(_cfg(tmp_path, "  n_timesteps: 1000\n  env_kwargs:\n    wear_pricing: linear\n"))
