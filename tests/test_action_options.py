"""The env options of the learned-agent studies: the servo current's apply-rate limit
(``current_rise_rate``, part of the plant) and the lock penalty that grows with speed
(``lock_penalty_per_speed``, a reward option). Off by default, with every trajectory unchanged."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.env_util import make_vec_env

import brake_env  # noqa: F401  (registers the envs)
from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SIM_V1, SimulationParams, check_sim_option
from brake_env.vector import AircraftBrakeVectorEnv
from train.envs import make_env
from train.sb3_vec import BrakeSB3VecEnv

RATE = 0.05  # A/s: 0.5 mA per 10 ms control period


def _fly(env, actions, seed=3):
    env.reset(seed=seed)
    out = []
    for a in actions:
        obs, r, te, tr, info = env.step(np.array([a], np.float32))
        out.append((obs.copy(), r, float(env.unwrapped.campaign.state[K.S_CURRENT])))
        if te or tr:
            return out, info
    return out, info


def test_rise_limit_bounds_every_increase_and_never_a_release():
    env = gym.make("brake_env/AircraftBrake-v1", scenario="heavy/dry_asphalt", current_rise_rate=RATE)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.3, 1.3, 3000)
    out, _ = _fly(env, actions)
    i = np.array([c for _, _, c in out])
    di = np.diff(np.concatenate([[0.0], i]))
    assert di.max() <= RATE * 0.01 * (1 + 1e-12)  # at most 0.5 mA more per control period
    asked = (np.clip(actions[: len(i)].astype(np.float32).astype(float), -1, 1) + 1) * 0.5 * 0.040
    assert np.all(i <= asked + 1e-15)  # never more than asked: a release passes at once
    released = np.flatnonzero(asked < np.concatenate([[0.0], i[:-1]]))
    assert released.size > 100 and np.array_equal(i[released], asked[released])
    # the observation's last action is the current applied
    assert np.allclose([o[-1] for o, _, _ in out], 2 * i / 0.040 - 1, atol=1e-6)


def test_default_is_off_and_unchanged_bit_for_bit():
    assert SimulationParams().current_rise_rate is None and SIM_V1.lock_penalty_per_speed == 0.0
    actions = np.random.default_rng(1).uniform(-1, 1, 1500)
    a, _ = _fly(gym.make("brake_env/AircraftBrake-v1", scenario="light/wet_asphalt"), actions)
    b, _ = _fly(gym.make("brake_env/AircraftBrake-v1", scenario="light/wet_asphalt", current_rise_rate=1e6), actions)
    assert len(a) == len(b) and all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(a, b, strict=True))


def test_lock_penalty_grows_with_the_speed_at_the_lock_and_in_the_reward_terms():
    full = np.ones(400)
    base, info0 = _fly(gym.make("brake_env/AircraftBrake-v1", scenario="medium_a/wet_asphalt"), full)
    env = gym.make("brake_env/AircraftBrake-v1", scenario="medium_a/wet_asphalt", lock_penalty_per_speed=0.25)
    scaled, info1 = _fly(env, full)
    assert info0["end_reason"] == info1["end_reason"] == "locked" and len(base) == len(scaled)
    v = float(env.unwrapped.campaign.state[K.S_V])
    assert v > 3.0
    assert scaled[-1][1] == pytest.approx(base[-1][1] - 0.25 * v, rel=1e-12)
    assert all(x[1] == y[1] for x, y in zip(base[:-1], scaled[:-1], strict=True))  # only the lock step
    terms = info1["landing"]["reward_terms"]
    assert terms["lock"] == pytest.approx(-(SIM_V1.lock_penalty + 0.25 * v), rel=1e-12)
    assert sum(terms.values()) == pytest.approx(sum(r for _, r, _ in scaled), abs=1e-9)


@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_single_envs_with_the_options(autoreset):
    n, steps = 3, 1200
    kw = {"current_rise_rate": RATE, "lock_penalty_per_speed": 0.1}
    venv = AircraftBrakeVectorEnv(n, version=1, autoreset_mode=autoreset, **kw)
    singles = [AircraftBrakeEnv(version=1, **kw) for _ in range(n)]
    obs, _ = venv.reset(seed=11)
    so = np.stack([e.reset(seed=11 + i)[0] for i, e in enumerate(singles)])
    assert np.array_equal(obs, so)
    rng = np.random.default_rng(2)
    pending = np.zeros(n, bool)
    ends = 0
    for t in range(steps):
        if t == steps // 2:
            venv = pickle.loads(pickle.dumps(venv))
        a = rng.uniform(0.2, 1, (n, 1)).astype(np.float32)  # (hard braking: the wheels lock, landings end)
        o, r, te, tr, _ = venv.step(a)
        for i, e in enumerate(singles):
            if pending[i]:  # NEXT_STEP: this step reset the sub-env
                oi, _ = e.reset()
                ri = 0.0
                pending[i] = False
            else:
                oi, ri, tei, tri, _ = e.step(a[i])
                if tei or tri:
                    ends += 1
                    if autoreset == AutoresetMode.SAME_STEP:
                        oi, _ = e.reset()
                    else:
                        pending[i] = True
            assert np.array_equal(o[i], oi) and r[i] == ri, (t, i)
    assert ends >= 2


def test_batched_adapter_slip_mode_equals_the_wrapper_with_the_rise_limit():
    n = 2
    batched = BrakeSB3VecEnv(n, seed=5, version=1, action_mode="slip", current_rise_rate=RATE)
    dummy = make_vec_env(lambda: make_env("slip", "v1", current_rise_rate=RATE), n_envs=n, seed=5)
    assert np.array_equal(batched.reset(), dummy.reset())
    rng = np.random.default_rng(3)
    for t in range(1500):
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        o1, r1, d1, _ = batched.step(a)
        o2, r2, d2, _ = dummy.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2), t


@pytest.mark.parametrize(
    ("key", "bad"),
    [
        ("current_rise_rate", 0.0),
        ("current_rise_rate", -1.0),
        ("current_rise_rate", float("nan")),
        ("current_rise_rate", float("inf")),
        ("current_rise_rate", True),
        ("current_rise_rate", "fast"),
        ("lock_penalty_per_speed", -0.1),
        ("lock_penalty_per_speed", float("nan")),
        ("lock_min_speed", -1.0),
        ("lock_min_speed", float("nan")),
        ("lock_slip", 0.0),
        ("lock_slip", 1.5),
        ("lock_slip", float("inf")),
    ],
)
def test_bad_option_values_are_refused_with_the_field_named(key, bad):
    with pytest.raises(ValueError, match=key):
        gym.make("brake_env/AircraftBrake-v1", **{key: bad})
    with pytest.raises(ValueError, match=key):
        check_sim_option(key, bad)


def test_a_configuration_sets_the_options_and_a_bad_one_is_refused(tmp_path):
    from train.agent_config import load_config

    good = tmp_path / "ppo_rise.yml"
    good.write_text(
        "brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  policy: MlpPolicy\n"
        "  env_kwargs:\n    current_rise_rate: 0.05\n    lock_penalty_per_speed: 0.1\n"
        "    lock_min_speed: 1.5\n    lock_slip: 5e-1\n"
    )
    cfg = load_config(good)
    assert cfg.current_rise_rate == 0.05 and cfg.lock_penalty_per_speed == 0.1
    assert cfg.lock_min_speed == 1.5 and cfg.lock_slip == 0.5  # (the training lock criterion)
    bad = tmp_path / "ppo_bad.yml"
    bad.write_text("brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  env_kwargs:\n    current_rise_rate: -2\n")
    with pytest.raises(ValueError, match="current_rise_rate"):
        load_config(bad)
    bad.write_text("brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  env_kwargs:\n    lock_slip: 2\n")
    with pytest.raises(ValueError, match="lock_slip"):
        load_config(bad)
    unknown = tmp_path / "ppo_unknown.yml"
    unknown.write_text("brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  env_kwargs:\n    rise: 1\n")
    with pytest.raises(ValueError, match="env_kwargs may only set"):
        load_config(unknown)


def test_a_trained_model_is_evaluated_with_its_rise_limit(tmp_path):
    """brake train records the limit in model.json; loading the model applies it, the training-only
    reward option is not; a corrupt value in model.json is refused."""
    import json

    from train.cli.train import main
    from train.policies import load_policy

    out = tmp_path / "m"
    rc = main(["--action-mode", "direct", "--timesteps", "256", "--n-envs", "4", "--current-rise-rate", "0.05",
               "--lock-penalty-per-speed", "0.1", "--eval-every", "0", "--checkpoint-every", "0",
               "--scenarios", "light/dry_asphalt", "--no-progress", "--out", str(out)])  # fmt: skip
    assert rc == 0
    meta = json.loads((out / "model.json").read_text())
    assert meta["current_rise_rate"] == 0.05 and meta["settings"]["lock_penalty_per_speed"] == 0.1
    pol = load_policy(out / "model.zip")
    assert pol.env_kwargs["current_rise_rate"] == 0.05 and "lock_penalty_per_speed" not in pol.env_kwargs
    assert pol.make_env().unwrapped.sim.current_rise_rate == 0.05
    from train.evaluation import evaluate

    _, summary = evaluate(pol, "light/dry_asphalt", 0)
    assert summary["plant_options"] == {"current_rise_rate": 0.05}  # (the eval JSON names it)
    # brake benchmark --models: seeds flown with different limits are not one agent
    import shutil

    from train.protocol import model_sources

    mods = tmp_path / "mods"
    mods.mkdir()
    for k, rise in ((0, 0.05), (1, None)):
        for suffix in (".zip", ".vecnormalize.pkl"):
            src = out / ("model.zip" if suffix == ".zip" else "vecnormalize.pkl")
            shutil.copy(src, mods / f"seed{k}{suffix}")
        (mods / f"seed{k}.json").write_text(json.dumps({**meta, "current_rise_rate": rise}))
    with pytest.raises(ValueError, match="same env options"):
        model_sources(mods)
    meta["current_rise_rate"] = "fast"
    (out / "model.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="current_rise_rate"):
        load_policy(out / "model.zip")


@pytest.mark.parametrize("bad", ["0", "true", "1.5", "100", "'4'"])
def test_a_configuration_with_a_bad_history_is_refused_when_read(tmp_path, bad):
    from train.agent_config import load_config

    f = tmp_path / "ppo_h.yml"
    f.write_text(f"brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  env_kwargs:\n    history: {bad}\n")
    with pytest.raises(ValueError, match="ppo_h.yml: env_kwargs history"):
        load_config(f)


def test_a_configuration_reads_a_yaml_exponent_without_a_dot_as_the_number(tmp_path):
    from train.agent_config import load_config

    f = tmp_path / "ppo_e.yml"
    f.write_text("brake_env/AircraftBrake-v1:\n  n_timesteps: 1000\n  env_kwargs:\n    current_rise_rate: 5e-2\n")
    assert load_config(f).current_rise_rate == 0.05


@pytest.mark.parametrize("bad", [True, False, np.True_])
def test_a_bool_is_not_a_scenario(bad):
    from brake_env.params import get_config, get_scenario

    for fn in (get_scenario, get_config):
        with pytest.raises(ValueError, match="as a scenario"):
            fn(bad)
    with pytest.raises(ValueError, match="as a scenario"):
        gym.make("brake_env/AircraftBrake-v1", scenario=bad)
    env = AircraftBrakeEnv(version=1)
    env.reset(seed=0)
    before = env.campaign.state.copy()
    with pytest.raises(ValueError, match="as a scenario"):
        env.reset(options={"scenario": bad})
    assert np.array_equal(env.campaign.state, before)


@pytest.mark.parametrize("key", ["true_state_info", "fixed_info"])
def test_on_off_arguments_take_only_bools(key):
    with pytest.raises(ValueError, match=f"{key} must be True or False"):
        AircraftBrakeEnv(**{key: "no"})
    assert getattr(AircraftBrakeEnv(**{key: np.True_}), key) is True
    if key == "true_state_info":
        with pytest.raises(ValueError, match="true_state_info must be True or False"):
            AircraftBrakeVectorEnv(2, true_state_info=1)


def test_two_outputs_of_one_command_may_not_name_the_same_file(tmp_path, capsys):
    from train.cli.eval import main

    x = tmp_path / "x"
    with pytest.raises(SystemExit) as e:
        main(["--scenarios", "0", "--json", str(x), "--csv", str(tmp_path / "." / "x"), "--no-progress"])
    assert e.value.code == 2 and "--json and --csv name the same file" in capsys.readouterr().err
    assert not x.exists()
