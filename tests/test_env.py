"""The Gymnasium environment: API conventions, determinism, persistent wear, bad input."""

import pickle

import gymnasium as gym
import numpy as np
import pytest

from baselines.fastpath import simulate_landing
from baselines.pid import PIDPolicy
from brake_env import ENV_ID, BrakeState
from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.landing import BrakeCampaign
from brake_env.params import SimulationParams, get_scenario


def rollout(env, policy=None, seed=None, options=None, max_steps=100_000):
    obs, info = env.reset(seed=seed, options=options)
    policy = policy or PIDPolicy()
    if hasattr(policy, "reset"):
        policy.reset()
    obs_l, rew_l = [obs], []
    for _ in range(max_steps):
        obs, r, te, tr, info = env.step(policy(obs))
        obs_l.append(obs)
        rew_l.append(r)
        if te or tr:
            break
    return np.array(obs_l), np.array(rew_l), te, tr, info


def test_gymnasium_check_env_passes_without_warnings(no_warnings):
    from gymnasium.utils.env_checker import check_env

    check_env(gym.make(ENV_ID).unwrapped)
    check_env(gym.make(ENV_ID, render_mode="rgb_array").unwrapped)


def test_sb3_check_env_passes_without_warnings(no_warnings):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(ENV_ID))


def test_make_and_string_entry_point():
    env = gym.make("brake_env:brake_env/AircraftBrake-v0")
    assert env.observation_space.dtype == np.float32 and env.action_space.dtype == np.float32
    assert env.action_space.shape == (1,) and env.observation_space.shape == (5,)


def test_same_seed_same_trajectory_bit_for_bit():
    a = rollout(gym.make(ENV_ID), seed=11)
    b = rollout(gym.make(ENV_ID), seed=11)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    c = rollout(gym.make(ENV_ID), seed=12)
    assert len(c[0]) != len(a[0]) or not np.array_equal(c[0], a[0])


def test_env_and_fast_path_identical():
    env = gym.make(ENV_ID)
    for name in ("heavy/wet_asphalt", "light/ice"):
        obs, rew, te, tr, info = rollout(env, seed=5, options={"scenario": name})
        res = simulate_landing(BrakeCampaign(), np.random.default_rng(5), get_scenario(name))
        assert info["landing"] == res.summary
        # the trace's measured speed is the unclipped measurement behind obs[0]
        assert np.array_equal(np.float32(np.clip(res.column("v_meas") / 60.0, 0, 1.5)), obs[:, 0])
        assert len(rew) == len(res.trace) - 1


def test_fast_path_with_drawn_scenarios_follows_env_resets():
    env = gym.make(ENV_ID)
    first = rollout(env, seed=3)[4]["landing"]
    second = rollout(env)[4]["landing"]
    camp = BrakeCampaign()
    rng = np.random.default_rng(3)
    assert simulate_landing(camp, rng, record=False).summary == first
    assert simulate_landing(camp, rng, record=False).summary == second


def test_pickle_round_trip_mid_landing_continues_identically():
    env = gym.make(ENV_ID)
    env.reset(seed=2, options={"scenario": "medium_a/snow"})
    pol = PIDPolicy()
    obs = None
    for _ in range(150):
        obs, *_ = env.step(np.array([-0.85], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    out = []
    for e in (env, clone):
        pol.reset()
        o, seq = obs, []
        for _ in range(400):
            o, r, te, tr, _ = e.step(pol(o))
            seq.append((o.copy(), r))
            if te or tr:
                break
        out.append(seq)
    assert len(out[0]) == len(out[1])
    assert all(np.array_equal(x[0], y[0]) and x[1] == y[1] for x, y in zip(*out, strict=True))


def test_wear_persists_across_episodes_and_seed_starts_new_campaign():
    env = gym.make(ENV_ID)
    rollout(env, seed=0)
    g1 = env.unwrapped.brake_state.gamma
    rollout(env)
    st = env.unwrapped.brake_state
    assert st.landings == 2 and st.gamma > g1 > 0
    rollout(env, seed=0)
    assert env.unwrapped.brake_state.landings == 1 and env.unwrapped.brake_state.gamma == g1


def test_brake_state_option_and_end_of_life_replacement(tmp_path):
    env = gym.make(ENV_ID)
    worn = BrakeState(gamma=BrakeState().gamma_f * 0.9999, landings=300)
    path = tmp_path / "brake.json"
    worn.save(path)
    _, _, te, tr, info = rollout(env, seed=1, options={"brake_state": str(path), "scenario": "heavy/dry_asphalt"})
    assert te and info["end_reason"] == "end_of_life" and info["landing"]["rul_true"] == 0.0
    _, info = env.reset()
    assert info["brake_replaced"] and env.unwrapped.brake_state.landings == 0


def test_faulty_profile_option():
    env = gym.make(ENV_ID)
    env.reset(seed=0, options={"profile": "faulty"})
    assert env.unwrapped.campaign.degradation.name == "faulty"
    assert env.unwrapped.brake_state.profile == "faulty"


def test_termination_reasons_and_summary_keys():
    env = gym.make(ENV_ID)
    _, _, te, tr, info = rollout(
        env, seed=0, options={"scenario": "light/ice"}, policy=lambda o: np.ones(1, np.float32)
    )
    assert te and not tr and info["end_reason"] == "locked" and info["landing"]["locked"]
    env2 = gym.make(ENV_ID, sim=SimulationParams(max_time=2.0))
    _, _, te, tr, info = rollout(env2, seed=0)
    assert tr and not te and info["end_reason"] == "time_limit"
    keys = {
        "stopping_distance_m",
        "stopping_time_s",
        "slip_rmse",
        "peak_slip",
        "locked",
        "brake_energy_J",
        "wear_gamma",
        "cumulative_gamma",
        "rul_true",
        "scenario",
        "landing",
    }
    assert keys <= set(info["landing"])
    assert {"slip", "mu_b", "brake_torque_Nm", "gamma"} <= set(info["true_state"])


def test_observation_hides_truth_and_stays_in_space():
    env = gym.make(ENV_ID, true_state_info=True)
    env.action_space.seed(4)
    obs, info = env.reset(seed=4)
    assert "true_state" in info
    for _ in range(300):
        obs, r, te, tr, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert "true_state" in info
        if te or tr:
            break
    # the hidden brake (wear, mu_b, profile) does not reach the observations: two envs with the
    # same seed and actions but very different brakes observe the same thing until the brake acts
    worn = BrakeState(gamma=0.9 * BrakeState().gamma_f, landings=250, energy=4e8, profile="faulty")
    a, b = AircraftBrakeEnv(scenario="heavy/dry_asphalt"), AircraftBrakeEnv(scenario="heavy/dry_asphalt")
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9, options={"brake_state": worn})
    assert a.campaign.params[K.P_MUB] != b.campaign.params[K.P_MUB]  # the truth differs
    assert np.array_equal(oa, ob)
    for _ in range(30):  # brake released: mu_b plays no part, the observations stay equal
        oa, *_ = a.step(-1.0)
        ob, *_ = b.step(-1.0)
        assert np.array_equal(oa, ob)


@pytest.mark.parametrize("bad", [np.array([np.nan], np.float32), np.array([np.inf]), float("-inf")])
def test_non_finite_actions_raise_and_leave_state(bad):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    before = env.unwrapped.campaign.state.copy(), env.unwrapped.campaign.row
    with pytest.raises(ValueError, match="finite"):
        env.step(bad)
    assert np.array_equal(before[0], env.unwrapped.campaign.state) and before[1] == env.unwrapped.campaign.row


@pytest.mark.parametrize("bad", [np.zeros(2), np.zeros((1, 1, 2)), "full", [0.1, 0.2]])
def test_wrong_action_shapes_raise(bad):
    env = gym.make(ENV_ID)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


def test_out_of_range_actions_are_clipped():
    a, b = gym.make(ENV_ID), gym.make(ENV_ID)
    a.reset(seed=0, options={"scenario": "light/dry_asphalt"})
    b.reset(seed=0, options={"scenario": "light/dry_asphalt"})
    for _ in range(50):
        oa, ra, te, *_ = a.step(np.array([7.0], np.float32))
        ob, rb, *_ = b.step(1.0)
        assert np.array_equal(oa, ob) and ra == rb
        if te:
            break


def test_bad_options_and_arguments():
    env = gym.make(ENV_ID)
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"scenaro": "heavy/ice"})
    with pytest.raises(ValueError, match="unknown scenario"):
        env.reset(seed=0, options={"scenario": "heavy/mud"})
    with pytest.raises(ValueError, match="profile"):
        env.reset(seed=0, options={"profile": "melting"})
    with pytest.raises(ValueError, match="brake_state"):
        env.reset(seed=0, options={"brake_state": 42})
    with pytest.raises(ValueError):
        AircraftBrakeEnv(scenario="nowhere/ice")
    with pytest.raises(ValueError):
        AircraftBrakeEnv(render_mode="ansi")
    with pytest.raises(ValueError, match="substeps"):
        AircraftBrakeEnv(substeps=0)


def test_bad_reset_options_leave_the_campaign_untouched():
    env = gym.make(ENV_ID)
    rollout(env, seed=0)
    state = env.unwrapped.brake_state
    with pytest.raises(ValueError):
        env.reset(options={"brake_state": {"format": "garbage"}})
    assert env.unwrapped.brake_state == state


def test_step_after_end_requires_reset():
    env = AircraftBrakeEnv(sim=SimulationParams(max_time=0.05))
    env.reset(seed=0)
    for _ in range(5):
        *_, te, tr, _ = env.step(0.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0.0)


def test_render_rgb_array():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options={"scenario": "heavy/dry_asphalt"})
    for _ in range(50):
        env.step(np.full(1, -0.6, np.float32))
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0


def test_control_period_and_substeps_are_configurable():
    env = gym.make(ENV_ID, control_period=0.02, substeps=20)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    assert env.unwrapped.campaign.state[7] == pytest.approx(0.02)


def test_reward_components():
    env = AircraftBrakeEnv(scenario="heavy/dry_asphalt", wear_weight=0.0)
    env.reset(seed=0)
    v0 = env.unwrapped.campaign.state[1]
    _, r, *_ = env.step(-1.0)  # brake released: reward = speed lost/v0 - dt/t_ref
    v1 = env.unwrapped.campaign.state[1]
    assert r == pytest.approx((v0 - v1) / 61.0 - 0.01 / 60.0, rel=1e-9)


def test_any_finite_action_sequence_keeps_states_finite_and_obs_in_space():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    env = AircraftBrakeEnv()

    @settings(max_examples=25, deadline=None, derandomize=True)
    @given(
        seed=st.integers(0, 2**31 - 1),
        actions=st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), min_size=1, max_size=200),
    )
    def check(seed, actions):
        obs, _ = env.reset(seed=seed)
        for a in actions:
            obs, r, te, tr, _ = env.step(np.array([a], np.float32))
            assert env.observation_space.contains(obs) and np.isfinite(r)
            assert np.all(np.isfinite(env.campaign.state))
            if te or tr:
                break

    check()
