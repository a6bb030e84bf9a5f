"""Packing of the frozen parameter dataclasses into the kernels' flat vectors."""

from __future__ import annotations

import numpy as np

from . import kernels as K
from .params import GRAVITY, ModelParams, Scenario, SimulationParams, remaining_life_price

SPEED_SCALE = 60.0
"""Observation speed scale, m/s (about the heaviest touchdown speed)."""


_SIM_SLOTS = (
    (K.P_NSUB, "substeps"),
    (K.P_VSTOP, "stop_speed"),
    (K.P_VLOCK, "lock_min_speed"),
    (K.P_LAMLOCK, "lock_slip"),
    (K.P_LAMREF, "reference_slip"),
    (K.P_TMAX, "max_time"),
    (K.P_XRUNWAY, "runway_length"),
    (K.P_TREF, "time_scale"),
    (K.P_WWEAR, "wear_weight"),
    (K.P_CLOCK, "lock_penalty"),
    (K.P_COVERRUN, "overrun_penalty"),
    (K.P_WTIRE, "tire_wear_weight"),
    (K.P_EOL_ENDS, "end_of_life_ends_landing"),
    (K.P_CLOCK_V, "lock_penalty_per_speed"),
)
"""Parameter-vector slots filled straight from :class:`SimulationParams` fields."""


def pack_params(
    scenario: Scenario,
    model: ModelParams,
    sim: SimulationParams,
    *,
    mu_level: float,
    wear_multiplier: float,
    gamma0: float,
    gamma_f: float,
    gamma_ref: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Parameter vector of one landing (layout ``kernels.P_*``)."""
    p = np.zeros(K.N_PARAMS) if out is None else out
    p[K.P_SF_FLAG :] = 0.0  # no fault (brake_env.faults packs them after this)
    w, a, t, act, b, sen = model.wheel, model.aero, model.thrust, model.actuator, model.brake, model.sensors
    s = w.load_share
    dt = sim.control_period / sim.substeps
    n_delay = int(round(act.delay / dt))
    if n_delay > K.N_DELAY_MAX:
        raise ValueError(
            f"transport delay {act.delay} s is {n_delay} physics steps; at most {K.N_DELAY_MAX} "
            "are supported: use fewer substeps or a shorter delay"
        )
    cls = scenario.config.payload_class
    p[K.P_MASS] = s * scenario.config.mass
    p[K.P_V0] = scenario.config.touchdown_speed
    p[K.P_TH1] = scenario.runway.th1
    p[K.P_TH2] = scenario.runway.th2
    p[K.P_TH3] = scenario.runway.th3
    p[K.P_G] = GRAVITY
    p[K.P_RBAR] = w.radius
    p[K.P_J] = w.inertia
    p[K.P_KZ] = w.vertical_stiffness
    p[K.P_CZ] = w.vertical_damping
    p[K.P_LIFT] = s * 0.5 * a.air_density * a.reference_area * a.lift_coefficient
    p[K.P_DRAG] = s * 0.5 * a.air_density * a.reference_area * a.drag_coefficient
    p[K.P_THRUST0] = s * t.static_idle_thrust
    p[K.P_VT] = t.fade_speed
    p[K.P_IMAX] = act.max_current
    p[K.P_IDEAD] = act.dead_band_current
    p[K.P_ISAT] = act.saturation_current
    p[K.P_BETA] = act.gain_curvature
    p[K.P_WN] = 2.0 * np.pi * act.natural_frequency
    p[K.P_ZETA] = act.damping_ratio
    p[K.P_NDELAY] = n_delay
    p[K.P_PMAX] = act.max_pressure
    p[K.P_KB] = b.torque_gain
    p[K.P_REFF] = b.effective_radius
    p[K.P_MUB] = mu_level
    p[K.P_SHAPE_A] = b.shape_slope[cls]
    p[K.P_SHAPE_B] = b.shape_curvature[cls]
    p[K.P_WEARMULT] = wear_multiplier
    p[K.P_DT] = dt
    for index, name in _SIM_SLOTS:
        p[index] = getattr(sim, name)
    rise = sim.current_rise_rate
    p[K.P_IRISE] = np.inf if rise is None else rise * sim.control_period
    if sim.wear_pricing == "remaining":
        p[K.P_WWEAR] = sim.wear_weight * remaining_life_price(gamma0, gamma_f)
    p[K.P_SIG_V] = sen.speed_noise
    p[K.P_SIG_W] = sen.wheel_speed_noise
    p[K.P_SIG_P] = sen.pressure_noise
    p[K.P_GAMMAF] = gamma_f
    p[K.P_GREF] = gamma_ref
    p[K.P_GAMMA0] = gamma0
    p[K.P_VSCALE] = SPEED_SCALE
    p[K.P_TIRE_EREF] = tire_energy_reference() if sim.tire_wear_weight != 0.0 else 1.0
    return p


def tire_energy_reference() -> float:
    """Tire slip energy of an average nominal landing under the PID, J (the tire term's unit)."""
    from .tire import tire_calibration

    return float(tire_calibration()["tire_energy_per_landing_J"])


def validate_sim(sim: SimulationParams) -> None:
    """Raise ``ValueError`` unless ``sim`` is a :class:`SimulationParams` (which validates its fields)."""
    if not isinstance(sim, SimulationParams):
        raise ValueError(f"sim must be a SimulationParams, got {type(sim).__name__}")
