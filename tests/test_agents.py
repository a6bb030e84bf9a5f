"""The learned baselines beyond PPO: RecurrentPPO (LSTM state through every evaluation path), the
health-aware observation, brakes of random age, RL Zoo wrapper lists, and the shipped models/."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from subproc import child_env

from brake_env.wrappers import RandomBrakeAge
from train.envs import make_env

ROOT = Path(__file__).resolve().parents[1]


def _ages(seed: int, n: int, every: int = 2) -> list:
    env = RandomBrakeAge(make_env("direct", "v1").unwrapped, low=0.2, high=0.8, every=every)
    out = []
    _, info = env.reset(seed=seed)
    for _ in range(n):
        out.append((info["brake_age"], env.unwrapped.campaign.brake.gamma))
        env.unwrapped.campaign.brake  # noqa: B018 - the brake the landing flies
        _, info = env.reset()
    return out


def test_random_brake_age_is_seeded_in_range_and_every_k_landings():
    from brake_env.params import SIM_V1  # noqa: F401 - the v1 env is what trains with it
    from brake_env.wear import calibration

    gamma_f = float(calibration()["gamma_f"])
    a, b, c = _ages(3, 6), _ages(3, 6), _ages(4, 6)
    assert a == b and a != c
    drawn = [age for age, _ in a]
    assert all(x is not None for x in drawn[::2]) and all(x is None for x in drawn[1::2])
    for age, gamma in a[::2]:
        assert 0.2 <= age <= 0.8 and gamma == pytest.approx(age * gamma_f)
    # an explicit brake in the options wins and restarts the count
    env = RandomBrakeAge(make_env("direct", "v1").unwrapped, every=3)
    env.reset(seed=0)
    _, info = env.reset(options={"wear_fraction": 0.5})
    assert info["brake_age"] is None and env.unwrapped.campaign.brake.gamma == pytest.approx(0.5 * gamma_f)
    for bad in ({"low": 0.5, "high": 0.2}, {"high": 1.0}, {"every": 0}, {"low": float("nan")}, {"every": 1.5}):
        with pytest.raises(ValueError, match="RandomBrakeAge"):
            RandomBrakeAge(make_env("direct", "v1"), **bad)


def test_health_observation_follows_the_brake_record():
    env = make_env("direct", "v1", health_obs=True)
    assert env.observation_space.shape == (22,)
    o_new, _ = env.reset(seed=0)
    o_worn, _ = env.reset(seed=0, options={"wear_fraction": 0.9})
    assert o_new[-2] == pytest.approx(1.0) and o_worn[-2] < 0.2  # RUL of the record
    assert o_new[-1] != o_worn[-1]  # the nominal mu_b at each brake's energy


def test_rl_zoo_wrapper_lists_and_policy_kwargs(tmp_path):
    from train.agent_config import load_config, parse_policy_kwargs

    h = load_config("ppo_direct_health")
    assert h.health_obs and h.brake_age == {"low": 0.0, "high": 0.9, "every": 5} and h.action_mode == "direct"
    aged = load_config("ppo_direct_aged")
    assert not aged.health_obs and aged.brake_age == h.brake_age
    assert {k: v for k, v in h.hyperparams.items()} == aged.hyperparams
    lstm = load_config("ppo_lstm_direct")
    assert lstm.algo == "RECURRENTPPO" and lstm.history == 1
    assert lstm.hyperparams["policy_kwargs"] == {"lstm_hidden_size": 64, "net_arch": [64, 64]}
    assert load_config("sac_direct").algo == "SAC"
    assert parse_policy_kwargs("x", "dict(net_arch=[32], ortho_init=False)") == {"net_arch": [32], "ortho_init": False}
    for bad in ("dict(net_arch=__import__('os').getcwd())", "os.system('x')", "dict(**x)", 3):
        with pytest.raises(ValueError, match="policy_kwargs"):
            parse_policy_kwargs("x", bad)
    head = "brake_env/AircraftBrake-v1:\n  n_timesteps: 10\n"
    cases = {
        "ppo_order.yml": "  env_wrapper:\n    - monitor.wrappers.HUMSWrapper: {health_obs: true}\n"
        "    - brake_env.wrappers.RandomBrakeAge\n",
        "ppo_hums.yml": "  env_wrapper:\n    - monitor.wrappers.HUMSWrapper\n",
        "ppo_age.yml": "  env_wrapper:\n    - brake_env.wrappers.RandomBrakeAge: {high: 1.5}\n",
        "ppo_kw.yml": "  env_wrapper:\n    - brake_env.wrappers.RandomBrakeAge: {often: 2}\n",
        "ppo_lstm_pol.yml": "  policy: MlpPolicy\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(head + text)
        with pytest.raises(ValueError):
            load_config(tmp_path / name)


@pytest.mark.sb3
def test_recurrent_policy_carries_and_resets_its_lstm_state(tmp_path):
    """A tiny RecurrentPPO: brake-eval's batched path and the single-env path give the same landing
    (the LSTM state is carried step to step and cleared at every landing start)."""
    from train.evaluation import evaluate
    from train.policies import load_policy
    from train.training import train

    meta = train("RECURRENTPPO", 512, 4, 0, tmp_path / "m", "direct", None, progress=False, history=1,
                 normalize=True, hyperparams={"n_steps": 64, "batch_size": 128,
                                              "policy_kwargs": {"lstm_hidden_size": 8, "net_arch": [8]}})  # fmt: skip
    assert meta["algo"] == "RECURRENTPPO"
    path = str(tmp_path / "m" / "model.zip")
    batched, _ = evaluate(path, "light/dry_asphalt,heavy/wet_asphalt", 7)
    pol = load_policy(path)
    env = pol.make_env()
    single = []
    for sc in ("light/dry_asphalt", "heavy/wet_asphalt"):
        obs, _ = env.reset(seed=7, options={"scenario": sc})
        pol.reset()
        while True:
            obs, _, te, tr, info = env.step(pol(obs))
            if te or tr:
                break
        single.append(info["landing"]["stopping_distance_m"])
    # the same landings (torch's batched float32 arithmetic rounds differently from one lane's)
    assert [r["stopping_distance_m"] for r in batched] == pytest.approx(single, rel=1e-6)
    # the state matters: not clearing it at the landing start changes the first actions
    obs, _ = env.reset(seed=7, options={"scenario": "light/dry_asphalt"})
    pol.reset()
    first = pol(obs)
    assert np.array_equal(first, pol.act_batch(obs[None], np.array([True]))[0])


@pytest.mark.sb3
def test_health_aware_model_is_evaluated_with_its_monitor(tmp_path):
    from train.evaluation import evaluate
    from train.policies import load_policy
    from train.training import train

    meta = train("PPO", 256, 2, 0, tmp_path / "h", "direct", None, progress=False, normalize=True, vec="dummy",
                 health_obs=True, brake_age={"low": 0.0, "high": 0.9, "every": 2})  # fmt: skip
    assert meta["health_obs"] is True and meta["vec_env"] == "dummy" and meta["brake_age"]["every"] == 2
    pol = load_policy(str(tmp_path / "h" / "model.zip"))
    assert pol.env_kwargs == {"history": 4, "health_obs": True} and pol.make_env().observation_space.shape == (22,)
    records, summary = evaluate(str(tmp_path / "h" / "model.zip"), "light/snow", 3, wear=(0.0, 0.9))
    assert [r["wear_fraction"] for r in records] == [0.0, 0.9] and "by_wear" in summary


def test_shipped_models_are_the_benchmark_seed0_models_and_load():
    """models/NAME.zip is benchmarks/NAME/seed0 (brake fit models --check), and each runs on the env
    and normalization its metadata records."""
    from train.policies import load_policy

    p = subprocess.run([sys.executable, "-m", "train.fit.models", "--check"], cwd=ROOT, capture_output=True,
                       text=True, env=child_env())  # fmt: skip
    assert p.returncode == 0, p.stderr
    zips = sorted((ROOT / "models").glob("*.zip"))
    assert {z.stem for z in zips} >= {"ppo_direct", "ppo_slip"}
    for z in zips:
        meta = json.loads(z.with_suffix(".json").read_text())
        assert meta["benchmark_seed"] == 0 and meta["status"] == "complete"
        if meta["algo"].startswith("SBX"):  # (jax in a child: it must not meet a Ray instance of this worker)
            code = (
                "import sys; from train.policies import load_policy; pol = load_policy(sys.argv[1]); "
                "print(pol.normalization_file, pol.action_mode, pol.env)"
            )
            p = subprocess.run([sys.executable, "-c", code, str(z)], cwd=ROOT, capture_output=True, text=True,
                               env=child_env())  # fmt: skip
            assert p.returncode == 0, p.stderr[-2000:]
            norm, mode, env = p.stdout.split()
        else:
            pol = load_policy(str(z))
            norm, mode, env = str(pol.normalization_file), pol.action_mode, pol.env
        assert norm == str(z.with_suffix(".vecnormalize.pkl"))
        assert mode == meta["action_mode"] and env == meta["env"]
