"""SB3 VecEnv adapter over the batched env."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

from brake_env.env import AircraftBrakeEnv
from brake_env.params import SimulationParams
from train.sb3_vec import BrakeSB3VecEnv

SIM = SimulationParams(max_time=0.5)


def test_same_step_autoreset_matches_single_env():
    n, seed = 3, 21
    venv = BrakeSB3VecEnv(n, seed=seed, sim=SIM)
    obs = venv.reset()
    envs = [AircraftBrakeEnv(sim=SIM) for _ in range(n)]
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(obs[i], e.reset(seed=seed + i)[0])
    assert venv.reset_infos[0]["landing_number"] == 1 and venv.reset_infos[0]["cost"] == 0.0
    rng = np.random.default_rng(0)
    n_trunc = n_term = 0
    for _ in range(160):
        a = rng.uniform(-1, 0.5, (n, 1)).astype(np.float32)
        a[0] = 1.0  # sub-env 0 locks its wheel: terminations
        obs, rew, done, infos = venv.step(a)
        assert rew.dtype == np.float32 and done.dtype == np.bool_ and len(infos) == n
        for i, e in enumerate(envs):
            so, sr, te, tr, sinfo = e.step(a[i])
            assert np.float32(sr) == rew[i] and done[i] == (te or tr) and infos[i]["cost"] == sinfo["cost"]
            if te or tr:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], so)
                assert infos[i]["TimeLimit.truncated"] == (tr and not te)
                assert infos[i]["landing"] == sinfo["landing"]
                so, _ = e.reset()
                assert venv.reset_infos[i]["cost"] == 0.0
                n_trunc += tr
                n_term += te
            else:
                assert "terminal_observation" not in infos[i]
            np.testing.assert_array_equal(obs[i], so)
    assert n_trunc > 0 and n_term > 0


def test_attrs_and_methods():
    venv = BrakeSB3VecEnv(2, seed=0)
    venv.reset()
    assert venv.get_attr("profile_name") == ["nominal", "nominal"]
    assert [b.landings for b in venv.get_attr("brake_state")] == [0, 0]
    assert venv.env_is_wrapped(object) == [False, False]
    venv.set_attr("render_mode", None, indices=[1])
    assert venv.observation_space.shape == (5,) and venv.action_space.shape == (1,)
    with pytest.raises(ValueError):
        BrakeSB3VecEnv()


@pytest.mark.sb3
def test_ppo_with_vecnormalize_and_vecmonitor():
    venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(8, seed=0, sim=SIM)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    assert model.num_timesteps == 512  # two rollouts of 32 steps x 8 envs
    assert len(model.ep_info_buffer) > 0  # VecMonitor saw landings end
    obs = venv.reset()
    act, _ = model.predict(obs, deterministic=True)
    assert act.shape == (8, 1)


@pytest.mark.sb3
def test_sac_runs():
    venv = VecMonitor(BrakeSB3VecEnv(4, seed=1, sim=SIM))
    model = SAC("MlpPolicy", venv, learning_starts=32, batch_size=32, train_freq=8, seed=0, device="cpu")
    model.learn(total_timesteps=128)
    assert model.num_timesteps == 128  # 32 steps of 4 envs
    assert model.replay_buffer.size() == 32
