"""Integrator convergence, stability in every scenario, and the PID over the pool."""

import numpy as np
import pytest

from baselines.fastpath import simulate_landing
from baselines.pid import PIDParams
from brake_env.landing import BrakeCampaign
from brake_env.params import SCENARIOS, SimulationParams, get_scenario


def land(name, substeps=10, seed=0, pid=None, **kw):
    camp = BrakeCampaign(sim=SimulationParams(substeps=substeps, **kw))
    return simulate_landing(camp, np.random.default_rng(seed), get_scenario(name), pid=pid)


@pytest.mark.parametrize("runway", ["dry_asphalt", "snow", "ice"])
@pytest.mark.parametrize("config", ["light", "heavy"])
def test_default_step_within_one_percent_of_converged_reference(config, runway):
    name = f"{config}/{runway}"
    default = land(name, 10).summary["stopping_distance_m"]
    fine = land(name, 100).summary["stopping_distance_m"]
    finer = land(name, 125).summary["stopping_distance_m"]
    assert abs(finer / fine - 1) < 2e-3, "reference itself not converged"
    assert abs(default / fine - 1) < 0.01


def test_open_loop_constant_pressure_converges_first_order():
    """Without the controller: a constant current on dry asphalt, errors shrink with dt."""
    from brake_env import kernels as K

    def dist(nsub):
        camp = BrakeCampaign(sim=SimulationParams(substeps=nsub))
        camp.begin_landing(np.random.default_rng(0), get_scenario("heavy/dry_asphalt"))
        while camp.status == K.RUNNING:
            camp.step(-0.2)
        return camp.state[K.S_X]

    d = {n: dist(n) for n in (5, 10, 20, 125)}
    e5, e10, e20 = (abs(d[n] / d[125] - 1) for n in (5, 10, 20))
    assert e10 < 0.01 and e20 < e10 < e5


def test_stable_in_all_scenarios_to_stop_speed():
    for sc in SCENARIOS:
        res = land(sc.name)
        tr = res.trace
        assert np.all(np.isfinite(tr)), sc.name
        assert res.summary["stopped"], sc.name
        assert tr[-1, 6] <= 1.0 + 1e-9  # true speed at the end
        assert np.all(tr[:, 7] >= 0.0)  # wheel speed never negative


def test_pid_stops_every_scenario_without_lock():
    for sc in SCENARIOS:
        s = land(sc.name, seed=sc.index).summary
        assert s["stopped"] and not s["locked"], (sc.name, s["end_reason"])
        assert s["peak_slip"] < 0.5


def test_full_brake_locks_the_wheel_on_ice():
    from brake_env import kernels as K

    camp = BrakeCampaign()
    camp.begin_landing(np.random.default_rng(0), get_scenario("light/ice"))
    while camp.status == K.RUNNING:
        camp.step(1.0)
    assert camp.summary()["locked"] and camp.summary()["end_reason"] == "locked"


def test_energy_balance_of_a_landing():
    """Brake energy is the kinetic energy of the wheel's share minus what drag, thrust and tire took."""
    res = land("heavy/dry_asphalt")
    s = res.summary
    m_eq = 0.45 * 4450
    ke = 0.5 * m_eq * 61.0**2
    assert 0.3 * ke < s["brake_energy_J"] < 1.05 * ke


def test_time_limit_truncates():
    res = land("heavy/ice", max_time=5.0)
    assert res.summary["end_reason"] == "time_limit" and not res.summary["stopped"]
    assert res.summary["stopping_time_s"] == pytest.approx(5.0, abs=0.011)


def test_pid_params_validation_of_dt_follows_env():
    assert PIDParams().dt == SimulationParams().control_period
