"""The batched SB3 adapter's slip and residual modes, brake ages and the monitor's health
observation: bit for bit the wrapped single envs in a DummyVecEnv (observations, rewards, dones,
landing summaries, HUMS reports, terminal observations, reset infos), over autoresets."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env

from train.envs import make_env
from train.sb3_vec import BrakeSB3VecEnv

AGE = {"low": 0.1, "high": 0.8, "every": 1}


@pytest.mark.parametrize(
    ("mode", "age", "version"),
    [("slip", None, 1), ("residual", None, 1), ("direct", AGE, 1), ("slip", AGE, 1), ("slip", None, 0)],
)
def test_batched_modes_equal_the_wrapped_single_envs(mode, age, version):
    n, steps = 3, 2600
    extra = {} if age is None else {"brake_age": age}
    batched = BrakeSB3VecEnv(n, seed=7, version=version, action_mode=mode, **extra)
    dummy = make_vec_env(lambda: make_env(mode, f"v{version}", brake_age=age), n_envs=n, seed=7)
    assert batched.observation_space == dummy.observation_space
    assert np.array_equal(batched.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    ended = 0
    for t in range(steps):
        if t == steps // 2:  # a pickled adapter goes on bit for bit (the PID state travels with it)
            batched = pickle.loads(pickle.dumps(batched))
        a = rng.uniform(-1.2, 1.2, (n, 1)).astype(np.float32)
        o1, r1, d1, i1 = batched.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2), t
        for k in np.flatnonzero(d2):
            ended += 1
            assert i1[k]["landing"] == i2[k]["landing"]
            assert np.array_equal(i1[k]["terminal_observation"], i2[k]["terminal_observation"])
            assert batched.reset_infos[k].get("brake_age") == dummy.reset_infos[k].get("brake_age")
    assert ended >= 2  # (landings ended, autoresets compared)


def test_batched_mode_errors():
    venv = BrakeSB3VecEnv(2, seed=0, version=1, action_mode="slip")
    venv.reset()
    with pytest.raises(ValueError, match="finite; sub-envs \\[1\\]"):
        venv.step(np.array([[0.0], [np.nan]], np.float32))
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 1), np.float32))
    with pytest.raises(ValueError, match="unknown action mode"):
        BrakeSB3VecEnv(2, action_mode="slipp")
    with pytest.raises(ValueError, match="slip_range"):
        BrakeSB3VecEnv(2, action_mode="slip", slip_range=(0.3, 0.1))
    with pytest.raises(ValueError, match="brake_age"):
        BrakeSB3VecEnv(2, brake_age={"low": 0.0, "hi": 0.5})
    with pytest.raises(ValueError, match="RandomBrakeAge"):
        BrakeSB3VecEnv(2, brake_age={"low": 0.5, "high": 0.1})


@pytest.mark.parametrize(("mode", "age", "low", "high"), [("slip", None, -1.2, 1.2), ("direct", AGE, -0.3, 0.2)])
def test_batched_health_observation_equals_the_hums_wrapper(mode, age, low, high):
    """HUMSWrapper(health_obs=True) outermost over the wrappers, against the adapter's monitors."""
    import json

    n, steps = 2, 2800
    extra = {} if age is None else {"brake_age": age}
    batched = BrakeSB3VecEnv(n, seed=3, version=1, action_mode=mode, health_obs=True, **extra)
    dummy = make_vec_env(lambda: make_env(mode, "v1", health_obs=True, brake_age=age), n_envs=n, seed=3)
    assert batched.observation_space == dummy.observation_space
    assert np.array_equal(batched.reset(), dummy.reset())
    rng = np.random.default_rng(1)
    reports = 0
    for t in range(steps):
        a = rng.uniform(low, high, (n, 1)).astype(np.float32)
        o1, r1, d1, i1 = batched.step(a)
        o2, r2, d2, i2 = dummy.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2), t
        for k in np.flatnonzero(d2):
            reports += 1
            assert json.dumps(i1[k]["hums"], sort_keys=True) == json.dumps(i2[k]["hums"], sort_keys=True)
            assert np.array_equal(i1[k]["terminal_observation"], i2[k]["terminal_observation"])
    assert reports >= 2
    batched.reset(), dummy.reset()  # a reset mid-landing: the cut landing's report, as the wrapper's
    cut1, cut2 = batched.reset_infos[0].get("hums_interrupted"), dummy.reset_infos[0].get("hums_interrupted")
    assert cut1 is not None and json.dumps(cut1, sort_keys=True) == json.dumps(cut2, sort_keys=True)
