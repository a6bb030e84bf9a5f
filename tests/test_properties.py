"""Laws that hold for every input (hypothesis): determinism for any seed, slip within [-1, 1],
brake energy and wear never negative nor decreasing within a landing, for any action sequence."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SCENARIO_NAMES, SimulationParams

SIM = SimulationParams(max_time=4.0)
SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


@settings(max_examples=20, **SETTINGS)
@given(seed=st.integers(0, 2**63 - 1), scenario=st.sampled_from(SCENARIO_NAMES), a=st.floats(-1, 1))
def test_same_seed_same_trajectory_for_any_seed(seed, scenario, a):
    out = []
    for _ in range(2):
        env = AircraftBrakeEnv(scenario=scenario, sim=SIM)
        obs, _ = env.reset(seed=seed)
        traj = [obs]
        for _ in range(120):
            obs, r, te, tr, _ = env.step(np.array([a], np.float32))
            traj.append(np.append(obs, r))
            if te or tr:
                break
        out.append(np.concatenate(traj))
    assert np.array_equal(out[0], out[1])


@settings(max_examples=30, **SETTINGS)
@given(
    scenario=st.sampled_from(SCENARIO_NAMES),
    actions=st.lists(st.floats(-10, 10, allow_nan=False), min_size=1, max_size=60),
    seed=st.integers(0, 10_000),
)
def test_slip_energy_and_wear_laws_for_any_actions(scenario, actions, seed):
    env = AircraftBrakeEnv(scenario=scenario, sim=SIM, true_state_info=True)
    env.reset(seed=seed)
    s = env.campaign.state
    energy, gamma = 0.0, 0.0
    k = 0
    while True:
        _, _, te, tr, info = env.step(actions[k % len(actions)])
        k += 1
        ts = info["true_state"]
        assert -1.0 <= ts["slip"] <= 1.0
        assert ts["speed_mps"] >= 0.0 and ts["wheel_speed_radps"] >= 0.0
        assert s[K.S_ENERGY] >= energy >= 0.0  # brake energy never negative, never falls
        assert s[K.S_GAMMA] >= gamma >= 0.0
        energy, gamma = s[K.S_ENERGY], s[K.S_GAMMA]
        if te or tr:
            break
