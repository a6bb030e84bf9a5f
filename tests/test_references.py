"""The kernels against independent references: a scipy Radau integration of the spec's ODE, the
energy balance, the actuator's analytic step response and the Burckhardt closed forms.

Every tolerance is written here from the spec or the measurement (never imported from the
code under test); the comment next to each gives the value measured when it was set.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_model import CASES, CHECK_RTOL, EB, Reference, X, currents_summary, fly, matches, stored

from baselines import PIDPolicy
from brake_env import kernels as K
from brake_env.landing import BrakeCampaign
from brake_env.params import RUNWAYS, ModelParams, SimulationParams, get_scenario

SPEC_RUNWAYS = {  # spec section 2 (Burckhardt 1993)
    "dry_asphalt": (1.2801, 23.99, 0.52),
    "wet_asphalt": (0.857, 33.822, 0.347),
    "dry_concrete": (1.1973, 25.168, 0.5373),
    "dry_cobblestone": (1.3713, 6.4565, 0.6691),
    "wet_cobblestone": (0.4004, 33.708, 0.1204),
    "snow": (0.1946, 94.129, 0.0646),
    "ice": (0.05, 306.39, 0.0),
}


def pid_currents(name: str, seed: int = 0):
    """Fly the PID in the kernel; returns (recorded currents per control period, summary, mu_b level)."""
    camp = BrakeCampaign()
    obs = camp.begin_landing(np.random.default_rng(seed), get_scenario(name)).copy()
    pid = PIDPolicy()
    currents = []
    while camp.status == K.RUNNING:
        camp.step(float(pid(obs)[0]))
        currents.append(camp.state[K.S_CURRENT])
        obs = camp.obs.copy()
    return np.array(currents), camp.summary(), float(camp.params[K.P_MUB])


def replay(name: str, currents, mu_level: float, substeps: int) -> float:
    """Stopping distance of the kernel replaying the recorded currents at another physics step
    (holding the last current if a coarser step stops later than the recording)."""
    camp = BrakeCampaign(sim=SimulationParams(substeps=substeps))
    camp.begin_landing(np.random.default_rng(0), get_scenario(name))
    camp.params[K.P_MUB] = mu_level
    imax = camp.model.actuator.max_current
    for k in range(10 * len(currents)):
        camp.step(2.0 * currents[min(k, len(currents) - 1)] / imax - 1.0)
        if camp.status != K.RUNNING:
            break
    assert camp.status == K.STOPPED, f"{name} at {substeps} sub-steps: {K.STATUS_NAMES[camp.status]}"
    return float(camp.state[K.S_X])


REF_CASES = [
    pytest.param("light/dry_asphalt", True, id="light-dry_asphalt"),
    pytest.param("heavy/dry_asphalt", True, id="heavy-dry_asphalt"),
    pytest.param("light/ice", False, id="light-ice"),
    pytest.param("heavy/ice", False, id="heavy-ice"),
]


@pytest.mark.parametrize("name, integrate", REF_CASES)
def test_stopping_distance_agrees_with_the_radau_reference(name, integrate):
    """The dry landings integrate the reference here (a few seconds) and also hold the stored one to
    it; the ice landings (50 s of Radau each) use the stored reference of
    ``tests/data/radau_references.json`` (``python tests/reference_model.py --check`` recomputes it),
    once the PID's currents are shown to be the ones that drove it."""
    currents, summary, mu = pid_currents(name)
    ref_file = stored(name)
    assert matches(currents_summary(currents), ref_file), (
        f"{name}: the PID's currents are not those of the stored reference: "
        "rerun python tests/reference_model.py --write (and --check)"
    )
    assert ref_file["mu_level"] == pytest.approx(mu, rel=1e-12)
    if integrate:
        ref = Reference(get_scenario(name), ModelParams(), mu)
        _, y = fly(ref, currents, 0.01, 0.010)
        d_ref, e_ref = y[X], y[EB]
        # the file is this reference's output (other machines round differently: CHECK_RTOL)
        assert ref_file["distance_m"] == pytest.approx(d_ref, rel=CHECK_RTOL)
        assert ref_file["brake_energy_J"] == pytest.approx(e_ref, rel=CHECK_RTOL)
    else:
        d_ref, e_ref = ref_file["distance_m"], ref_file["brake_energy_J"]
    d10 = summary["stopping_distance_m"]  # the env's default physics step, 1 ms
    d20 = replay(name, currents, mu, 20)
    assert replay(name, currents, mu, 10) == d10  # the replay is the landing
    # spec: within 1 % of a converged reference at the default step (measured 0.001-0.18 %)
    assert abs(d10 / d_ref - 1) < 0.005
    # at 0.5 ms within 0.1 % (measured 0.07-0.09 % on dry asphalt, < 0.002 % on ice)
    assert abs(d20 / d_ref - 1) < 1e-3
    # first order: the error halves with the step, so the extrapolation 2 d20 - d10 is exact
    # to within 0.01 % (measured < 0.001 %)
    assert abs((2 * d20 - d10) / d_ref - 1) < 1e-4
    # brake energy (measured 0.06-0.3 % at 1 ms)
    assert abs(summary["brake_energy_J"] / e_ref - 1) < 0.01


def test_stored_references_cover_every_case_and_a_changed_drive_is_caught():
    assert set(CASES) == {p.values[0] for p in REF_CASES}
    currents, _, _ = pid_currents("light/dry_asphalt")
    summary = currents_summary(currents)
    assert matches(summary, stored("light/dry_asphalt"))
    nudged = currents.copy()
    nudged[100] *= 1.001  # one period's current 0.1 % higher: not the stored drive
    assert not matches(currents_summary(nudged), stored("light/dry_asphalt"))
    assert not matches(currents_summary(currents[:-1]), stored("light/dry_asphalt"))


@pytest.mark.parametrize("name", ["heavy/dry_asphalt", "light/dry_asphalt"])
def test_first_order_convergence_ratio(name):
    currents, summary, mu = pid_currents(name)
    d = {n: replay(name, currents, mu, n) for n in (10, 20, 40)}
    # first order in dt: the differences of successive halvings shrink by 2 (measured 1.89 and 2.25)
    ratio = (d[10] - d[20]) / (d[20] - d[40])
    assert 1.7 < ratio < 2.5, ratio


def energy_terms(name: str, seed: int = 0, slip_ref: float | None = None, sim=None) -> dict[str, float]:
    """Fly the PID physics step by physics step and sum the energy flows from the kernel's state
    with the reference's force formulas (state at the start of each step, as the kernel does).
    ``slip_ref``: the PID tracks that slip instead of its own 0.07 (a skidding controller)."""
    from baselines.pid import PIDParams

    camp = BrakeCampaign() if sim is None else BrakeCampaign(sim=sim)
    sc = get_scenario(name)
    obs = camp.begin_landing(np.random.default_rng(seed), sc).copy()
    s, p = camp.state, camp.params
    ref = Reference(sc, camp.model, float(p[K.P_MUB]))
    pid = PIDPolicy() if slip_ref is None else PIDPolicy(PIDParams(slip_ref=slip_ref))
    dt = camp.sim.control_period / camp.sim.substeps
    e = {"brake": 0.0, "slip": 0.0, "drag": 0.0, "thrust": 0.0}
    ke0 = ref.kinetic_energy([0.0, s[K.S_V], s[K.S_W]])
    status = K.RUNNING
    while status == K.RUNNING:
        p_cmd, v_before, g_before, nsub = K.control_begin(s, p, float(pid(obs)[0]))
        for _ in range(nsub):
            y = [s[K.S_X], s[K.S_V], s[K.S_W], s[K.S_Z], s[K.S_ZD], s[K.S_P]]
            fz, r, fx, tb, drag, thrust = ref.forces(y)
            e["brake"] += tb * y[2] * dt
            e["slip"] += fx * (y[1] - y[2] * r) * dt
            e["drag"] += drag * y[1] * dt
            e["thrust"] += thrust * y[1] * dt
            K.physics_step(s, p, p_cmd)
        status = K.control_end(s, p, camp.next_noise(), camp.obs, v_before, g_before, nsub)[1]
        obs = camp.obs.copy()
    e["kinetic"] = ke0 - ref.kinetic_energy([0, s[K.S_V], s[K.S_W]])
    e["kernel_brake"] = float(s[K.S_ENERGY])
    e["kernel_tire"] = float(s[K.S_TIRE_E])
    e["summary_tire"] = camp.summary()["tire_energy_J"]
    return e


@pytest.mark.parametrize("name", ["light/dry_asphalt", "heavy/dry_asphalt", "heavy/snow", "light/ice"])
def test_energy_balance_closes(name):
    e = energy_terms(name)
    assert e["brake"] == pytest.approx(e["kernel_brake"], rel=1e-12)  # the kernel's own brake energy
    assert e["slip"] == pytest.approx(e["kernel_tire"], rel=1e-9)  # and its tire slip energy
    assert e["summary_tire"] == e["kernel_tire"]
    # kinetic energy = brake + tire slip + drag - thrust (measured within 0.02-0.25 %)
    balance = (e["brake"] + e["slip"] + e["drag"] - e["thrust"]) / e["kinetic"]
    assert abs(balance - 1) < 5e-3
    # the PID's tire slip takes 5-7 % of it (measured 5.4-6.6 %)
    assert 0.04 < e["slip"] / e["kinetic"] < 0.08


@pytest.mark.parametrize(
    "name, slip_ref",
    [("light/ice", 0.5), ("medium_a/snow", 0.3), ("heavy/dry_cobblestone", 0.3), ("light/wet_asphalt", 0.6)],
)
def test_energy_balance_closes_under_v1_when_the_tire_skids(name, slip_ref):
    """AircraftBrake-v1's settings with a controller far past the friction peak (the tire takes up to
    half of the energy, or the wheel locks): kinetic = brake + tire slip + drag - thrust within 0.5 %."""
    from brake_env.params import SIM_V1

    e = energy_terms(name, slip_ref=slip_ref, sim=SIM_V1)
    assert e["slip"] == pytest.approx(e["kernel_tire"], rel=1e-9)
    balance = (e["brake"] + e["slip"] + e["drag"] - e["thrust"]) / e["kinetic"]
    assert abs(balance - 1) < 5e-3, balance
    assert e["slip"] / e["kinetic"] > 0.2  # the tire, not the brake, took a large share


def _step_response(substeps: int, current: float, duration: float = 0.4):
    camp = BrakeCampaign(sim=SimulationParams(substeps=substeps))
    camp.begin_landing(np.random.default_rng(0), get_scenario("heavy/dry_asphalt"))
    s, p = camp.state, camp.params
    dt = camp.sim.control_period / substeps
    p_cmd = K.commanded_pressure(p, current)
    n = int(round(duration / dt))
    pres = np.empty(n)
    for k in range(n):
        K.physics_step(s, p, p_cmd)
        pres[k] = s[K.S_P]
    return np.arange(1, n + 1) * dt, pres, p_cmd


@pytest.mark.parametrize("substeps, tol", [(100, 0.01), (10, 0.04)])
def test_actuator_step_response_is_second_order_plus_delay(substeps, tol):
    """Constant current from rest: the pressure follows the analytic 12 Hz, zeta 0.7 response after 10 ms."""
    fn, zeta, delay = 12.0, 0.7, 0.010  # spec section 3
    t, pres, p_cmd = _step_response(substeps, 0.5 * 0.040)  # action 0: half of i_max
    wn = 2 * math.pi * fn
    wd = wn * math.sqrt(1 - zeta**2)
    tau = np.maximum(t - delay, 0.0)
    ana = p_cmd * (1 - np.exp(-zeta * wn * tau) * (np.cos(wd * tau) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * tau)))
    assert np.all(pres[t <= delay + 1e-12] == 0.0)  # nothing before the transport delay
    assert pres[t > delay + 1.5e-3].min() > 0.0  # and something right after it
    # largest error / commanded pressure: measured 0.0028 at 0.1 ms, 0.028 at the default 1 ms
    # (semi-implicit Euler); a 5 % change of f_n moves the response by 0.034
    assert np.abs(pres - ana).max() / p_cmd < tol
    assert pres[-1] == pytest.approx(p_cmd, rel=1e-3)  # settles at the commanded pressure
    if substeps == 100:  # overshoot exp(-zeta pi / sqrt(1 - zeta^2)) = 4.6 % (measured 4.5 %)
        overshoot = pres.max() / p_cmd - 1
        assert overshoot == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), abs=0.003)


def test_servo_valve_static_map_dead_band_saturation_and_pressure_bound():
    camp = BrakeCampaign()
    camp.begin_landing(np.random.default_rng(0), get_scenario("heavy/dry_asphalt"))
    p = camp.params
    pmax = 200e5  # spec: 200 bar
    assert K.commanded_pressure(p, 0.0) == 0.0
    assert K.commanded_pressure(p, 0.002) == 0.0  # dead band 2 mA
    assert K.commanded_pressure(p, 0.038) == pytest.approx(pmax)  # saturation 38 mA
    assert K.commanded_pressure(p, 0.040) == pytest.approx(pmax)
    # curvature 0.25: P = P_max (0.75 u + 0.25 u^2); u = 0.5 at 20 mA
    assert K.commanded_pressure(p, 0.020) == pytest.approx(pmax * (0.75 * 0.5 + 0.25 * 0.25))
    # full command: the 4.6 % overshoot is cut at P_max
    s = camp.state
    top = 0.0
    for _ in range(500):
        K.physics_step(s, p, K.commanded_pressure(p, 0.040))
        top = max(top, s[K.S_P])
    assert top == pmax


@pytest.mark.parametrize("runway", sorted(SPEC_RUNWAYS))
def test_burckhardt_peak_against_the_closed_form(runway):
    th1, th2, th3 = SPEC_RUNWAYS[runway]
    rw = next(r for r in RUNWAYS if r.name == runway)
    assert (rw.th1, rw.th2, rw.th3) == (th1, th2, th3)  # the spec's table, exactly
    lam = np.linspace(0.0, 1.0, 200_001)
    mu = np.array([K.burckhardt(x, th1, th2, th3)[0] for x in lam[::100]])
    if th3 > 0:
        peak = math.log(th1 * th2 / th3) / th2
        mu_peak = th1 - th3 / th2 - th3 * peak
        assert rw.peak_slip == pytest.approx(peak, rel=1e-12)
        assert lam[::100][mu.argmax()] == pytest.approx(peak, abs=1e-3)
        assert mu.max() == pytest.approx(mu_peak, rel=1e-6)
    else:  # ice: no peak, friction rises to th1 (1 - e^-th2)
        assert rw.peak_slip == 1.0 and np.all(np.diff(mu) >= 0.0)
        assert mu.max() == pytest.approx(th1 * (1 - math.exp(-th2)), rel=1e-12)
    # the slope the integrator uses is the derivative
    for x in (0.01, 0.05, 0.2, 0.6):
        h = 1e-7
        num = (K.burckhardt(x + h, th1, th2, th3)[0] - K.burckhardt(x - h, th1, th2, th3)[0]) / (2 * h)
        assert K.burckhardt(x, th1, th2, th3)[1] == pytest.approx(num, rel=1e-5)


def test_step_candidates_of_the_physics_contract():
    """``python tests/reference_model.py --steps`` (docs/model.md's table): against the stored Radau
    references, 5 sub-steps (a 2 ms step) keep every case within the 0.5 % distance tolerance
    (measured at most +0.355 %, light/dry asphalt), first order (the error doubles from 10)."""
    from reference_model import step_errors

    for row in step_errors((10, 5)):
        assert abs(row[5]) < 0.5, row
        if abs(row[10]) > 0.01:  # (the dry cases; ice is converged to 0.01 % at both)
            assert 1.8 < row[5] / row[10] < 2.2, row
