"""The lock criterion as an env option (``lock_min_speed``, ``lock_slip``) and as a training-only
option of ``brake train`` (``--lock-min-speed``, ``--lock-slip``): the training envs take it, the
validation passes and every evaluation keep the task's (3 m/s, 0.9)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import brake_env  # noqa: F401  (registers the envs)
from brake_env import kernels as K
from brake_env.params import SIM_V1
from brake_env.vector import AircraftBrakeVectorEnv


def _fly_late_brake(env, seed=3, light=-0.4):
    """Gentle braking until the aircraft is below 2.5 m/s, then full current (the wheel locks)."""
    obs, _ = env.reset(seed=seed)
    steps = 0
    while True:
        v = float(obs[-5]) * 60.0  # (the newest sample's reference speed)
        obs, r, te, tr, info = env.step(np.array([light if v > 2.5 else 1.0], np.float32))
        steps += 1
        if te or tr:
            return steps, info, float(env.unwrapped.campaign.state[K.S_V])


def test_the_task_criterion_is_3_m_s_and_0_9():
    assert SIM_V1.lock_min_speed == 3.0 and SIM_V1.lock_slip == 0.9


def test_a_lower_lock_speed_counts_the_lock_the_task_lets_pass():
    task = gym.make("brake_env/AircraftBrake-v1", scenario="medium_a/dry_asphalt")
    steps, info, _ = _fly_late_brake(task)
    assert info["end_reason"] == "stopped" and info["landing"]["low_speed_lock"]  # below 3 m/s: not a lock
    strict = gym.make("brake_env/AircraftBrake-v1", scenario="medium_a/dry_asphalt", lock_min_speed=1.0)
    steps1, info1, v = _fly_late_brake(strict)
    assert info1["end_reason"] == "locked" and 1.0 < v < 3.0 and steps1 < steps
    assert info1["landing"]["reward_terms"]["lock"] == -SIM_V1.lock_penalty


def test_a_lower_lock_slip_ends_the_skid_earlier_on_the_same_trajectory():
    full = np.ones((1, 400), np.float32)
    runs = []
    for kw in ({}, {"lock_slip": 0.3}):
        env = gym.make("brake_env/AircraftBrake-v1", scenario="medium_a/wet_asphalt", true_state_info=True, **kw)
        env.reset(seed=3)
        rows = []
        for a in full.T:
            obs, r, te, tr, info = env.step(a)
            rows.append((obs, r, info["true_state"]["slip"]))
            if te or tr:
                break
        runs.append((rows, info))
    (base, info0), (strict, info1) = runs
    assert info0["end_reason"] == info1["end_reason"] == "locked" and len(strict) < len(base)
    assert strict[-1][2] >= 0.3 and all(s < 0.3 for _, _, s in strict[:-1])
    assert all(np.array_equal(a[0], b[0]) and a[1] == b[1] for a, b in zip(base, strict[:-1], strict=False))


def test_the_vector_env_takes_the_criterion_for_every_sub_env():
    venv = AircraftBrakeVectorEnv(2, version=1, lock_min_speed=1.5, lock_slip=0.5)
    assert all(e.sim.lock_min_speed == 1.5 and e.sim.lock_slip == 0.5 for e in venv.envs)
    assert all(e.sim.wear_weight == SIM_V1.wear_weight for e in venv.envs)  # (the rest of v1's settings kept)


def test_brake_train_trains_on_its_criterion_and_validates_and_evaluates_on_the_task(tmp_path, capsys):
    from train.cli.train import main
    from train.policies import load_policy
    from train.training import _make_venv
    from train.validation import validation_vec_env

    out = tmp_path / "m"
    args = ["--action-mode", "direct", "--timesteps", "256", "--n-envs", "4", "--lock-min-speed", "1.5",
            "--lock-slip", "0.6", "--eval-every", "0", "--checkpoint-every", "0", "--scenarios",
            "light/dry_asphalt", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    settings = json.loads((out / "model.json").read_text())["settings"]
    assert settings["lock_min_speed"] == 1.5 and settings["lock_slip"] == 0.6
    train_env = _make_venv(settings).venv.venv.venv  # (VecNormalize, VecMonitor, the adapter, its vector env)
    assert all((e.sim.lock_min_speed, e.sim.lock_slip) == (1.5, 0.6) for e in train_env.envs)
    val = validation_vec_env(settings, landings=2)
    while hasattr(val, "venv"):
        val = val.venv
    assert all((e.sim.lock_min_speed, e.sim.lock_slip) == (3.0, 0.9) for e in val.envs)
    pol = load_policy(out / "model.zip")
    assert not {"lock_min_speed", "lock_slip"} & set(pol.env_kwargs)
    assert pol.make_env().unwrapped.sim.lock_min_speed == 3.0
    # a resume may not change the criterion
    import shutil

    from train.training import CHECKPOINT_DIR

    ck = out / CHECKPOINT_DIR
    ck.mkdir()
    for name in ("model.zip", "model.json"):
        shutil.copy(out / name, ck / name)
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main([*args[:-2], "--resume", "--lock-min-speed", "2.0", "--out", str(out)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--lock-min-speed 2.0 contradicts the checkpoint" in err
    assert "lock_min_speed 1.5" in err
