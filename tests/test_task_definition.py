"""What defines the v0 task, pinned to the documented values: every reward term, every observation
channel with its sensor noise, the faulty profile's rates. Values are written here from the env
docstring and the spec, never imported from the code under test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from baselines import PIDPolicy
from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.landing import BrakeCampaign
from brake_env.params import SimulationParams, get_scenario
from brake_env.wear import BrakeState, calibration, profile

V0 = {"light": 49.0, "heavy": 61.0}  # paper Table 1
DT, T_REF, WEAR_WEIGHT, NOMINAL_LIFE = 0.01, 60.0, 0.1, 303  # env docstring / paper 4.2
LOCK_PENALTY, OVERRUN_PENALTY, RUNWAY = 5.0, 1.0, 3000.0


def _expected_reward(v_before, v_after, g_before, g_after, v0):
    gamma_ref = calibration()["gamma_f"] / NOMINAL_LIFE
    return (v_before - v_after) / v0 - DT / T_REF - WEAR_WEIGHT * (g_after - g_before) / gamma_ref


def _fly(env, policy, v0):
    """Yield (reward, expected base reward, terminated, truncated, info, x) per step."""
    s = env.campaign.state
    v, g = s[K.S_V], env.campaign.true_state()["gamma"]
    while True:
        obs = env.campaign.obs.copy()
        _, r, te, tr, info = env.step(policy(obs))
        v2, g2 = s[K.S_V], info["true_state"]["gamma"]
        yield r, _expected_reward(v, v2, g, g2, v0), te, tr, info, s[K.S_X]
        v, g = v2, g2
        if te or tr:
            return


def test_progress_time_and_wear_terms_every_step():
    env = AircraftBrakeEnv(scenario="heavy/dry_asphalt", true_state_info=True)
    env.reset(seed=0)
    steps = list(_fly(env, PIDPolicy(), V0["heavy"]))
    total = 0.0
    for r, base, *_ in steps:
        assert r == pytest.approx(base, rel=1e-9, abs=1e-15)
        total += r
    s = steps[-1][4]["landing"]
    assert s["end_reason"] == "stopped" and s["return"] == pytest.approx(total, rel=1e-12)
    # over a landing: progress sums to (v0 - v_stop)/v0, the wear cost to w dgamma/gamma_ref
    wear_part = WEAR_WEIGHT * s["wear_gamma"] / (calibration()["gamma_f"] / NOMINAL_LIFE)
    n = round(s["stopping_time_s"] / DT)
    progress = total + n * DT / T_REF + wear_part
    assert progress == pytest.approx((61.0 - env.campaign.state[K.S_V]) / 61.0, rel=1e-9)
    # the wear cost of an average nominal landing is about the weight (docstring)
    assert 0.3 * WEAR_WEIGHT < wear_part < 3 * WEAR_WEIGHT


def test_wear_weight_scales_only_the_wear_term():
    rs = {}
    for w in (0.0, 0.1, 1.0):
        env = AircraftBrakeEnv(scenario="light/wet_asphalt", wear_weight=w, true_state_info=True)
        env.reset(seed=2)
        rs[w] = np.array([r for r, *_ in _fly(env, PIDPolicy(), V0["light"])])
    wear = rs[0.0] - rs[0.1]
    assert np.all(wear >= 0) and wear.sum() > 0
    np.testing.assert_allclose(rs[0.0] - rs[1.0], 10 * wear, rtol=1e-9, atol=1e-15)


def test_lock_penalty_on_the_locking_step_only():
    env = AircraftBrakeEnv(scenario="light/ice", true_state_info=True)
    env.reset(seed=0)
    steps = list(_fly(env, lambda o: np.ones(1, np.float32), V0["light"]))
    *before, last = steps
    for r, base, te, *_ in before:
        assert r == pytest.approx(base, rel=1e-9, abs=1e-15) and not te
    r, base, te, tr, info, _ = last
    assert te and not tr and info["end_reason"] == "locked"
    assert r == pytest.approx(base - LOCK_PENALTY, rel=1e-12)
    assert info["true_state"]["slip"] >= 0.9 and info["true_state"]["speed_mps"] > 3.0


def test_overrun_penalty_once_and_not_terminal():
    env = AircraftBrakeEnv(scenario="heavy/ice", true_state_info=True)
    env.reset(seed=0)
    steps = list(_fly(env, PIDPolicy(), V0["heavy"]))
    hits = [(k, r - base, x, te) for k, (r, base, te, _, _, x) in enumerate(steps) if abs(r - base) > 1e-9]
    info = steps[-1][4]
    assert len(hits) == 1
    k, extra, x, te = hits[0]
    assert extra == pytest.approx(-OVERRUN_PENALTY, abs=1e-12) and x > RUNWAY and not te
    assert info["landing"]["overrun"] and info["landing"]["stopped"]
    assert info["landing"]["stopping_distance_m"] > RUNWAY


# ---- observation channels ----------------------------------------------------------------------


def _loaded_radius_estimate(config, v_m):
    """The BCU's r_est = r_bar - (m_eq g - F_lift(v_ref))/k_z (env docstring; spec values)."""
    m_eq = 0.45 * config.mass
    lift = 0.45 * 0.5 * 1.225 * 15.0 * 0.4
    return 0.28 - max(0.0, (m_eq * 9.81 - lift * v_m * v_m) / 5.0e5)


def test_observation_channels_are_the_documented_functions_of_the_measurements():
    env = AircraftBrakeEnv(scenario="medium_a/snow")
    obs, _ = env.reset(seed=5)
    pid = PIDPolicy()
    cfg = get_scenario("medium_a/snow").config
    checked = 0
    for _ in range(3000):
        a = pid(obs)
        obs, _, te, tr, _ = env.step(a)
        v_m, w_m, p_m = env.campaign.last_measurement
        r_est = _loaded_radius_estimate(cfg, v_m)
        expect = [
            v_m / 60.0,
            w_m * r_est / 60.0,
            1.0 - w_m * r_est / max(v_m, 1.0),
            p_m / 200e5,
            float(np.clip(a[0], -1, 1)),
        ]
        lo, hi = env.observation_space.low, env.observation_space.high
        np.testing.assert_allclose(obs, np.clip(expect, lo, hi).astype(np.float32), rtol=2e-6, atol=2e-7)
        checked += 1
        if te or tr:
            break
    assert checked > 1000


def test_sensor_noise_levels():
    """Measured minus true over 30,000 control instants: std 0.05 m/s, 0.2 rad/s, 0.5 bar (env docstring)."""
    camp = BrakeCampaign(sim=SimulationParams(max_time=300.0))
    camp.begin_landing(np.random.default_rng(11), get_scenario("heavy/ice"))
    noise = []
    while camp.status == K.RUNNING:
        camp.step(-1.0)  # brake released: a long, quiet roll
        s = camp.state
        vm, wm, pm = camp.last_measurement
        noise.append((vm - s[K.S_V], wm - s[K.S_W], pm - s[K.S_P]))
    e = np.array(noise)
    n = e.shape[0]
    assert n >= 29_000
    sigma = np.array([0.05, 0.2, 0.5e5])
    # std within 2 % (the estimate's own spread is 0.4 %; a 5 % change is 12 of those)
    np.testing.assert_allclose(e.std(axis=0) / sigma, 1.0, atol=0.02)
    assert np.all(np.abs(e.mean(axis=0)) < 4 * sigma / math.sqrt(n))  # unbiased
    c = np.corrcoef(e.T)
    assert np.all(np.abs(c[np.triu_indices(3, 1)]) < 0.03)  # independent channels
    lag1 = [np.corrcoef(e[:-1, j], e[1:, j])[0, 1] for j in range(3)]
    assert np.all(np.abs(lag1) < 0.03)  # white


# ---- the faulty profile ------------------------------------------------------------------------


def test_faulty_profile_rates():
    f = profile("faulty")
    assert f.onset_landing == 50  # paper 4.3: after the 50th manoeuvre
    drops = [f.mu_drop(k) for k in (1, 50, 51, 52, 54, 55, 56, 100, 300)]
    assert drops == pytest.approx([0, 0, 0.012, 0.024, 0.048, 0.06, 0.06, 0.06, 0.06], abs=1e-15)
    assert profile("nominal").mu_drop(200) == 0.0
    assert f.wear_rate(50) == 1.0 and f.wear_rate(51) == f.wear_multiplier > 1.0


@pytest.mark.parametrize("landings, drop, mult", [(49, 0.0, False), (50, 0.012, True), (53, 0.048, True)])
def test_faulty_brake_in_the_env(landings, drop, mult):
    """The next landing's mu_b level is the nominal one minus the drop; its wear is multiplied."""
    out = {}
    for name in ("nominal", "faulty"):
        camp = BrakeCampaign(brake=BrakeState(gamma=1e10, landings=landings, energy=1e8, profile=name))
        camp.degradation = profile(name)
        camp.begin_landing(np.random.default_rng(0), get_scenario("heavy/wet_asphalt"))
        while camp.status == K.RUNNING:
            camp.step(0.0)
        out[name] = (camp.params[K.P_MUB], camp.state[K.S_GAMMA], camp.state[K.S_ARCHARD])
    assert out["nominal"][0] - out["faulty"][0] == pytest.approx(drop, abs=1e-12)
    ratio = out["faulty"][1] / out["faulty"][2]
    assert ratio == pytest.approx(profile("faulty").wear_multiplier if mult else 1.0, rel=1e-12)
    assert out["nominal"][1] == out["nominal"][2]


def test_wheel_stopped_before_the_aircraft_and_high_slip_time_are_reported():
    """Below the 3 m/s lock speed no lock is declared, but a wheel standing still is reported."""
    env = AircraftBrakeEnv(scenario="light/ice", true_state_info=True)
    env.reset(seed=0)
    stopped_t, high_t = 0.0, 0.0
    steps = list(_fly(env, PIDPolicy(), V0["light"]))
    for _, _, _, _, info, _ in steps:
        ts = info["true_state"]
        stopped_t += DT if ts["wheel_speed_radps"] <= 0.0 and ts["speed_mps"] > 1.0 else 0.0
        high_t += DT if ts["slip"] > 0.3 else 0.0
    s = steps[-1][4]["landing"]
    assert s["end_reason"] == "stopped" and s["low_speed_lock"]
    assert s["wheel_stopped_s"] == pytest.approx(stopped_t, abs=1e-9) and s["wheel_stopped_s"] > 5.0
    assert s["time_above_high_slip_s"] == pytest.approx(high_t, abs=1e-9)
    assert s["time_above_high_slip_s"] >= s["wheel_stopped_s"]  # a standing wheel has slip 1
    env.reset(seed=0, options={"scenario": "heavy/dry_asphalt"})
    s = list(_fly(env, PIDPolicy(), V0["heavy"]))[-1][4]["landing"]
    assert not s["low_speed_lock"] and s["wheel_stopped_s"] == 0.0 and s["time_above_high_slip_s"] == 0.0
