"""HUMSWrapper: check_env, any action source, SB3 vector envs, equivalence with the offline pipeline."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

from brake_env.env import AircraftBrakeEnv
from monitor import HUMSPipeline
from monitor.wrappers import HUMSWrapper

ENV_ID = "brake_env/AircraftBrake-v0"
WRAPPER_NOTICE = "is different from the unwrapped version"


@pytest.mark.parametrize("health_obs", [False, True])
def test_gymnasium_check_env(health_obs):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(HUMSWrapper(AircraftBrakeEnv(), health_obs=health_obs), skip_render_check=True)
    # gymnasium's checker emits this notice for *every* wrapper; nothing else may be raised
    msgs = [str(w.message) for w in caught if WRAPPER_NOTICE not in str(w.message) and "nopython" not in str(w.message)]
    assert msgs == []


@pytest.mark.parametrize("health_obs", [False, True])
def test_sb3_check_env(no_warnings, health_obs):
    from stable_baselines3.common.env_checker import check_env

    check_env(HUMSWrapper(gym.make(ENV_ID), health_obs=health_obs))


def test_wrapper_matches_offline_pipeline_with_pid():
    from baselines import PIDPolicy
    from baselines.lifetime import iter_lifetime

    env = HUMSWrapper(gym.make(ENV_ID), health_obs=True)
    pol = PIDPolicy()
    obs, _ = env.reset(seed=0)
    assert obs.shape == (7,) and obs[5] == 1.0
    reports = []
    for _ in range(3):
        pol.reset()
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(pol(obs[:5]))
            done = term or trunc
        reports.append(info["hums"])
        assert obs[5] == pytest.approx(info["hums"]["rul"]) and obs[6] == pytest.approx(info["hums"]["mu_b"])
        assert env.observation_space.contains(obs)
        obs, _ = env.reset()
    pipe = HUMSPipeline()
    for rep, (summ, res) in zip(reports, iter_lifetime("nominal", 0, record=True), strict=False):
        ref = pipe.process(res, summ["scenario"])
        for k in ("landing", "rul", "energy", "mu_b", "c_e", "flag"):
            assert rep[k] == pytest.approx(getattr(ref, k), rel=1e-12), k
    # a reset with a seed installs a new brake: the pipeline starts again
    env.reset(seed=1)
    assert env.pipeline.landings == 0 and env.pipeline.c_e == 0.0


def test_wrapper_with_random_actions():
    env = HUMSWrapper(gym.make(ENV_ID, scenario="heavy/wet_asphalt"))
    env.action_space.seed(0)
    env.reset(seed=3)
    for _ in range(2):
        done = False
        while not done:
            _, _, term, trunc, info = env.step(env.action_space.sample())
            done = term or trunc
        h = info["hums"]
        true = env.unwrapped.brake_state
        # the estimate follows the truth (measured pressure and wheel speed vs true ones)
        assert h["rul"] == pytest.approx(true.rul, abs=2e-4) and h["rul"] < 1.0
        assert h["energy"] > 0.0  # a random policy locks within a second: the observer has no time to settle
        env.reset()
    assert h["landing"] == 2


def test_wrapper_in_sb3_vector_envs():
    from stable_baselines3.common.vec_env import DummyVecEnv

    venv = DummyVecEnv([lambda: HUMSWrapper(gym.make(ENV_ID, scenario="medium_a/dry_asphalt"), health_obs=True)] * 2)
    venv.seed(0)
    obs = venv.reset()
    assert obs.shape == (2, 7)
    seen = [False, False]
    for _ in range(3000):
        obs, _, dones, infos = venv.step(np.full((2, 1), 0.2, dtype=np.float32))
        for i, d in enumerate(dones):
            if d:
                assert "hums" in infos[i] and infos[i]["hums"]["landing"] == 1
                seen[i] = True
        if all(seen):
            break
    assert all(seen)


def test_wrapper_rejects_other_envs():
    with pytest.raises(ValueError):
        HUMSWrapper(gym.make("CartPole-v1"))


def test_wrapper_follows_an_installed_used_brake():
    from brake_env.wear import BrakeState

    used = BrakeState(gamma=0.5 * BrakeState.new().gamma_f, landings=150, energy=3.0e8)
    env = HUMSWrapper(gym.make(ENV_ID), health_obs=True)
    obs, _ = env.reset(seed=0, options={"brake_state": used})
    assert env.pipeline.landings == 150 and env.pipeline.c_e == 3.0e8
    assert obs[5] == pytest.approx(0.5) and 0.3 < obs[6] < 0.45  # RUL of the record, nominal mu_b at its c_e
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(np.array([0.0], dtype=np.float32))
        done = term or trunc
    assert info["hums"]["landing"] == 151 and info["hums"]["rul"] < 0.5
