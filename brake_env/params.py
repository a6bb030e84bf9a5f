"""Model parameters as frozen dataclasses, SI units throughout.

Every number states where it comes from: *(paper)* for values of the paper
(Table 1, section 2), *(spec)* for values fixed by ``shared/spec/model.md``,
*(assumed)* for engineering choices where neither gives one, with the reason.
The physics kernels take these parameters packed into flat float64 arrays
(:mod:`brake_env.model` does the packing), so nothing here imports numba or
Gymnasium.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

GRAVITY = 9.81
"""Gravity acceleration, m/s^2."""


def check_number(
    obj: Any,
    name: str,
    lo: float = -math.inf,
    hi: float = math.inf,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    integer: bool = False,
    value: Any = None,
) -> float | int:
    """Validate field ``name`` of the frozen dataclass ``obj`` (or ``value``); returns the clean value.

    The value must be a real number (``bool`` is not), finite, within [lo, hi] (an open end with
    ``lo_open``/``hi_open``) and, with ``integer``, an ``int`` or NumPy integer (``1.5`` and
    ``True`` are rejected; ``np.int64(3)`` is stored as ``3``). A NumPy float is stored as a Python
    float. Raises ``ValueError`` naming the class and the field.
    """
    v = getattr(obj, name) if value is None else value
    where = f"{type(obj).__name__}.{name}"
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, kinds):
        raise ValueError(f"{where} must be {'an integer' if integer else 'a real number'}, got {v!r}")
    try:
        clean = int(v) if integer else float(v)
    except OverflowError:
        raise ValueError(f"{where} must be finite, got {v!r}") from None
    if not math.isfinite(clean):
        raise ValueError(f"{where} must be finite, got {v!r}")
    if clean < lo or clean > hi or (lo_open and clean == lo) or (hi_open and clean == hi):
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"{where} must be in {lb}{lo:g}, {hi:g}{rb}, got {v!r}")
    if value is None:
        object.__setattr__(obj, name, clean)
    return clean


def check_fields(obj: Any, ranges: dict[str, tuple]) -> None:
    """:func:`check_number` for every ``name: (lo, hi[, flags])`` of ``ranges``.

    ``flags`` is a string of ``"("`` (open low end), ``")"`` (open high end), ``"i"`` (integer).
    """
    for name, spec in ranges.items():
        lo, hi, flags = (*spec, "")[:3]
        check_number(obj, name, lo, hi, lo_open="(" in flags, hi_open=")" in flags, integer="i" in flags)


def check_sequence(obj: Any, name: str, n: int, lo: float, hi: float, increasing: bool = False) -> None:
    """A tuple field of ``n`` finite numbers in [lo, hi] (strictly increasing with ``increasing``)."""
    v = getattr(obj, name)
    where = f"{type(obj).__name__}.{name}"
    if not isinstance(v, (tuple, list)) or len(v) != n:
        raise ValueError(f"{where} must be a tuple of {n} numbers, got {v!r}")
    clean = tuple(float(check_number(obj, f"{name}[{k}]", lo, hi, value=x)) for k, x in enumerate(v))
    if increasing and any(b <= a for a, b in zip(clean, clean[1:], strict=False)):
        raise ValueError(f"{where} must be strictly increasing, got {v!r}")
    object.__setattr__(obj, name, clean)


@dataclass(frozen=True)
class AircraftConfig:
    """One payload configuration of the paper's Table 1.

    Attributes:
        name: short identifier used in scenario names.
        mass: aircraft mass m_a, kg *(paper, Table 1)*.
        touchdown_speed: initial speed of the braking manoeuvre v_a(0), m/s *(paper, Table 1)*.
        payload_class: 0 light, 1 medium, 2 heavy; selects the speed shape of mu_b
            *(paper 2.2: three characteristic behaviours tied to the payload)*.
    """

    name: str
    mass: float
    touchdown_speed: float
    payload_class: int

    def __post_init__(self) -> None:
        check_fields(self, {"mass": (0, 1e6, "("), "touchdown_speed": (0, 200, "("), "payload_class": (0, 2, "i")})


CONFIGS: tuple[AircraftConfig, ...] = (
    AircraftConfig("light", 2800.0, 49.0, 0),
    AircraftConfig("medium_a", 3150.0, 52.0, 1),
    AircraftConfig("medium_b", 3300.0, 53.0, 1),
    AircraftConfig("heavy", 4450.0, 61.0, 2),
)


@dataclass(frozen=True)
class Runway:
    """Burckhardt runway friction mu(lambda) = th1 (1 - exp(-th2 lambda)) - th3 lambda.

    Attributes:
        name: short identifier used in scenario names.
        th1, th2, th3: Burckhardt parameters *(Burckhardt 1993 standard sets, spec table)*.
        source: provenance of the set.
    """

    name: str
    th1: float
    th2: float
    th3: float
    source: str = "Burckhardt (1993), standard set"

    def __post_init__(self) -> None:
        check_fields(self, {"th1": (0, 3, "("), "th2": (0, 1e4, "("), "th3": (0, 3)})

    def mu(self, slip: float) -> float:
        """Tire-runway friction coefficient at slip in [0, 1]."""
        import math

        return self.th1 * (1.0 - math.exp(-self.th2 * slip)) - self.th3 * slip

    @property
    def peak_slip(self) -> float:
        """Slip of maximum friction, d mu/d lambda = 0 (1.0 when th3 == 0)."""
        import math

        if self.th3 <= 0.0:
            return 1.0
        return min(1.0, math.log(self.th1 * self.th2 / self.th3) / self.th2)


_WET_ASPHALT_RATIO = (0.857 / 1.2801, 33.822 / 23.99, 0.347 / 0.52)

RUNWAYS: tuple[Runway, ...] = (
    Runway("dry_asphalt", 1.2801, 23.99, 0.52),
    Runway("wet_asphalt", 0.857, 33.822, 0.347),
    Runway("dry_concrete", 1.1973, 25.168, 0.5373),
    Runway(
        "wet_concrete",
        1.1973 * _WET_ASPHALT_RATIO[0],
        25.168 * _WET_ASPHALT_RATIO[1],
        0.5373 * _WET_ASPHALT_RATIO[2],
        source=(
            "derived (assumed): dry concrete scaled parameter by parameter with the "
            "wet/dry ratios of the Burckhardt asphalt sets"
        ),
    ),
    Runway("dry_cobblestone", 1.3713, 6.4565, 0.6691),
    Runway("wet_cobblestone", 0.4004, 33.708, 0.1204),
    Runway("snow", 0.1946, 94.129, 0.0646),
    Runway("ice", 0.05, 306.39, 0.0),
)


@dataclass(frozen=True)
class Scenario:
    """One entry of the 32-scenario pool: a configuration on a runway (paper 4.1)."""

    index: int
    config: AircraftConfig
    runway: Runway

    @property
    def name(self) -> str:
        return f"{self.config.name}/{self.runway.name}"


SCENARIOS: tuple[Scenario, ...] = tuple(
    Scenario(ci * len(RUNWAYS) + ri, c, r) for ci, c in enumerate(CONFIGS) for ri, r in enumerate(RUNWAYS)
)
SCENARIO_NAMES: tuple[str, ...] = tuple(s.name for s in SCENARIOS)


def get_scenario(key: int | str | Scenario | tuple[str, str]) -> Scenario:
    """Look a scenario up by index, ``"config/runway"`` name or (config, runway) pair.

    Raises:
        ValueError: for an unknown name or an index outside 0..31.
    """
    if isinstance(key, Scenario):
        return key
    if isinstance(key, tuple) and len(key) == 2:
        key = f"{key[0]}/{key[1]}"
    if isinstance(key, str):
        try:
            return SCENARIOS[SCENARIO_NAMES.index(key)]
        except ValueError:
            raise ValueError(
                f"unknown scenario {key!r}; expected 'config/runway' with config in "
                f"{[c.name for c in CONFIGS]} and runway in {[r.name for r in RUNWAYS]}"
            ) from None
    if isinstance(key, (bool, np.bool_)):
        raise ValueError(f"cannot interpret {key!r} as a scenario (a name 'config/runway' or an index)")
    if isinstance(key, int) or hasattr(key, "__index__"):
        idx = int(key)
        if 0 <= idx < len(SCENARIOS):
            return SCENARIOS[idx]
        raise ValueError(f"scenario index {idx} out of range 0..{len(SCENARIOS) - 1}")
    raise ValueError(f"cannot interpret {key!r} as a scenario")


def get_config(key: AircraftConfig | Scenario | str | int | tuple[str, str]) -> AircraftConfig:
    """The aircraft configuration of ``key``: a configuration or its name (``"heavy"``), or anything
    :func:`get_scenario` accepts (a scenario, its name or index). Raises ``ValueError`` if unknown."""
    if isinstance(key, AircraftConfig):
        return key
    if isinstance(key, str) and "/" not in key:
        for c in CONFIGS:
            if c.name == key:
                return c
        raise ValueError(f"unknown configuration {key!r}; expected one of {[c.name for c in CONFIGS]}")
    return get_scenario(key).config


def select_scenarios(spec: str | None) -> tuple[Scenario, ...]:
    """Scenarios from a comma-separated list of names, config or runway names, or ``all``."""
    if spec is None or spec == "all":
        return SCENARIOS
    if not isinstance(spec, str) or not spec.strip(" ,"):
        raise ValueError(f"empty scenario selection {spec!r}: give 'all' or comma-separated names")
    out: list[Scenario] = []
    for part in (p.strip() for p in spec.split(",") if p.strip()):
        if "/" in part or part.isdigit():
            out.append(get_scenario(int(part) if part.isdigit() else part))
        elif part in [c.name for c in CONFIGS]:
            out.extend(s for s in SCENARIOS if s.config.name == part)
        elif part in [r.name for r in RUNWAYS]:
            out.extend(s for s in SCENARIOS if s.runway.name == part)
        else:
            get_scenario(part)  # raises a clear error
    return tuple(dict.fromkeys(out))


@dataclass(frozen=True)
class WheelParams:
    """Main wheel and tire.

    Attributes:
        load_share: share s of the aircraft carried (and braked) by the modelled
            wheel; two braked main wheels carry about 90 % of the weight *(spec, assumed)*.
        radius: unloaded tire radius r_bar, m *(spec, assumed trainer class)*.
        inertia: wheel, tire and rotor inertia J_w, kg m^2 *(spec, assumed)*.
        vertical_stiffness: tire vertical stiffness k_z, N/m *(spec, assumed)*.
        vertical_damping: tire vertical damping c_z, N s/m *(assumed: about 0.3 of
            critical damping for the equivalent mass of the heavy configuration)*.
    """

    load_share: float = 0.45
    radius: float = 0.28
    inertia: float = 1.0
    vertical_stiffness: float = 5.0e5
    vertical_damping: float = 1.5e4

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "load_share": (0, 1, "("),
                "radius": (0, 3, "("),
                "inertia": (0, 1e4, "("),
                "vertical_stiffness": (0, 1e10, "("),
                "vertical_damping": (0, 1e9),
            },
        )


@dataclass(frozen=True)
class AeroParams:
    """Aerodynamics in ground roll, F = 0.5 rho v^2 S C (paper eq. 4).

    Attributes:
        air_density: rho, kg/m^3 (ISA sea level).
        reference_area: S, m^2 *(spec, assumed trainer class)*.
        lift_coefficient: C_L in ground roll, flaps as landed *(spec range 0.3-0.5)*.
        drag_coefficient: C_D in ground roll *(spec range 0.08-0.12)*.
    """

    air_density: float = 1.225
    reference_area: float = 15.0
    lift_coefficient: float = 0.4
    drag_coefficient: float = 0.10

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "air_density": (0, 3, "("),
                "reference_area": (0, 1e4, "("),
                "lift_coefficient": (0, 5),
                "drag_coefficient": (0, 5),
            },
        )


@dataclass(frozen=True)
class ThrustParams:
    """Residual idle thrust map T(v) = T0 max(0, 1 - v/v_T) (paper 2.1: speed-dependent map).

    Attributes:
        static_idle_thrust: T0 at rest, N, whole aircraft. *(assumed: 0.8 kN, below
            the spec's suggested 1-2 kN because with 1-2 kN the light aircraft
            cannot stop on the ice runway at all: its maximum brake deceleration
            0.05 g = 0.49 m/s^2 is less than 1.5 kN / 2800 kg = 0.54 m/s^2)*.
        fade_speed: v_T, speed at which the idle thrust would vanish, m/s (ram drag).
    """

    static_idle_thrust: float = 800.0
    fade_speed: float = 150.0

    def __post_init__(self) -> None:
        check_fields(self, {"static_idle_thrust": (0, 1e7), "fade_speed": (0, 1e5, "(")})


@dataclass(frozen=True)
class ActuatorParams:
    """Electro-hydraulic servo valve and brake chamber (paper 2.2, Fig. 2).

    Current -> static nonlinear gain (dead band, curvature, saturation) ->
    commanded pressure -> transport delay -> second-order lag -> chamber pressure.

    Attributes:
        max_current: i_max, A (action +1) *(assumed: 40 mA servo valve)*.
        dead_band_current: current below which no pressure builds, A *(assumed)*.
        saturation_current: current above which the valve is fully open, A *(assumed)*.
        gain_curvature: beta of the static map P_cmd = P_max ((1-beta) u + beta u^2),
            u the normalized current between dead band and saturation *(assumed)*.
        natural_frequency: f_n of the pressure response, Hz *(spec: 10-15 Hz)*.
        damping_ratio: zeta *(spec: about 0.7)*.
        delay: transport delay, s *(spec: about 10 ms)*.
        max_pressure: P_max, Pa *(spec: about 200 bar, 3000 psi)*.
    """

    max_current: float = 0.040
    dead_band_current: float = 0.002
    saturation_current: float = 0.038
    gain_curvature: float = 0.25
    natural_frequency: float = 12.0
    damping_ratio: float = 0.7
    delay: float = 0.010
    max_pressure: float = 2.0e7

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "max_current": (0, 100, "("),
                "gain_curvature": (0, 1),
                "natural_frequency": (0, 1e4, "("),
                "damping_ratio": (0, 100, "("),
                "delay": (0, 1),
                "max_pressure": (0, 1e10, "("),
            },
        )
        check_number(self, "dead_band_current", 0, self.max_current, hi_open=True)
        check_number(self, "saturation_current", self.dead_band_current, self.max_current, lo_open=True)


@dataclass(frozen=True)
class BrakeParams:
    """Disc brake: torque T_b = K_b mu_b P_b (paper 2.2) and pad wear (paper 2.3, eq. 8).

    Attributes:
        torque_gain: K_b = piston area x effective radius x friction faces, m^3
            *(assumed: 2.3e-3 m^2 x 0.12 m x 4 faces = 1.1e-3; with mu_b = 0.30 at end
            of life and 200 bar it gives 6.6 kN m, above the 6.4 kN m the heavy
            configuration's tire can transmit at the dry-asphalt friction peak)*.
        effective_radius: R_eff of the pad contact in eq. (8), m *(assumed)*.
        mu_phase_breaks: wear fractions gamma/gamma_f at which the four phases of the
            mu_b level change (bedding-in, plateau, steady decline, end-of-life fade)
            *(paper 2.3: four GMM components; values assumed)*.
        mu_phase_levels: mu_b level at wear fraction 0 and at each break and at 1.
        mu_landing_scatter: standard deviation of the per-landing level scatter
            *(spec: 0.005-0.01; 0.010 assumed, the top of that range: with the speed
            shapes it gives the nominal GMM a largest conditional sigma of 0.0107, for
            which the power analysis yields the paper's window N = 3; 0.0095 gave N = 2)*.
        shape_slope, shape_curvature: per payload class (light, medium, heavy), the
            speed shape 1 + a (s - 1/2) + b (s^2 - 1/3) of mu_b within a manoeuvre,
            s = v_a / v_touchdown; both terms average to zero over s in [0, 1]
            *(paper 2.2: three characteristic shapes; values assumed)*.
    """

    torque_gain: float = 1.1e-3
    effective_radius: float = 0.12
    mu_phase_breaks: tuple[float, float, float] = (0.08, 0.45, 0.85)
    mu_phase_levels: tuple[float, float, float, float, float] = (0.36, 0.40, 0.39, 0.35, 0.31)
    mu_landing_scatter: float = 0.010
    shape_slope: tuple[float, float, float] = (0.10, 0.0, -0.12)
    shape_curvature: tuple[float, float, float] = (0.0, -0.25, 0.20)

    def __post_init__(self) -> None:
        check_fields(self, {"torque_gain": (0, 1, "("), "effective_radius": (0, 3, "("), "mu_landing_scatter": (0, 1)})
        check_sequence(self, "mu_phase_breaks", 3, 0, 1, increasing=True)
        if not (0 < self.mu_phase_breaks[0] and self.mu_phase_breaks[-1] < 1):
            raise ValueError(f"BrakeParams.mu_phase_breaks must lie in (0, 1), got {self.mu_phase_breaks!r}")
        check_sequence(self, "mu_phase_levels", 5, 0, 2)
        check_sequence(self, "shape_slope", 3, -10, 10)
        check_sequence(self, "shape_curvature", 3, -10, 10)

    def mu_level(self, wear_fraction: float) -> float:
        """Nominal mu_b level (manoeuvre mean) at wear fraction gamma/gamma_f (clipped to [0, 1])."""
        w = min(max(wear_fraction, 0.0), 1.0)
        xs = (0.0, *self.mu_phase_breaks, 1.0)
        ys = self.mu_phase_levels
        for k in range(len(xs) - 1):
            if w <= xs[k + 1]:
                f = (w - xs[k]) / (xs[k + 1] - xs[k])
                return ys[k] + f * (ys[k + 1] - ys[k])
        return ys[-1]


@dataclass(frozen=True)
class SensorParams:
    """What the brake control unit measures (spec section 6), with white Gaussian noise.

    Attributes:
        speed_noise: std of the reference ground speed, m/s *(assumed)*.
        wheel_speed_noise: std of the wheel speed, rad/s *(assumed)*.
        pressure_noise: std of the brake pressure, Pa *(assumed: 0.5 bar)*.
    """

    speed_noise: float = 0.05
    wheel_speed_noise: float = 0.2
    pressure_noise: float = 5.0e4

    def __post_init__(self) -> None:
        check_fields(self, {"speed_noise": (0, 100), "wheel_speed_noise": (0, 1e3), "pressure_noise": (0, 1e8)})


@dataclass(frozen=True)
class SimulationParams:
    """Integration, episode-end and reward settings.

    Attributes:
        control_period: BCU sample and action period, s.
        substeps: physics steps per control period (physics step = control_period/substeps).
        stop_speed: the landing ends, stopped, when v_a <= stop_speed, m/s.
        lock_slip: the wheel counts as locked when the true slip >= lock_slip ...
        lock_min_speed: ... while v_a > lock_min_speed, m/s.
        max_time: time limit of a landing, s (truncation).
        runway_length: overrun penalty once x passes it, m (not terminal).
        reference_slip: lambda_ref for the ``slip_rmse`` statistic (the PID's default).
        time_scale: t_ref of the time cost dt/t_ref in the reward, s.
        wear_weight: weight of the wear cost in the reward.
        lock_penalty: reward on the step that locks the wheel (subtracted).
        overrun_penalty: reward on the step that passes runway_length (subtracted).
        tire_wear_weight: weight of the tire-wear cost in the reward, per nominal landing of tire
            life (0 in v0: no tire term).
        end_of_life_ends_landing: True (v0): the landing ends, ``end_of_life``, the instant the
            brake reaches gamma_f; False (v1): the landing completes and the brake is flagged
            worn out at its end.
        wear_pricing: how the wear cost is priced (:data:`WEAR_PRICINGS`): ``"fixed"`` (v0 and
            v1): ``wear_weight`` per nominal landing of wear at every age; ``"remaining"``: by
            the remaining life, ``wear_weight`` times :func:`remaining_life_price` of the wear
            at touchdown (gamma_f / (gamma_f - gamma_0), at most :data:`WEAR_PRICE_CAP`): the
            same wear costs twice as much at half life and ten times as much at 90 %.
        current_rise_rate: largest rise of the servo current, A/s (``None``: no limit, the
            default). A BCU's apply-rate limit: each control period's current is at most
            ``current_rise_rate * control_period`` above the last one (a landing starts from 0 A);
            a release is never limited. It belongs to the controller's output path (the agent's
            side, as the slip mode's PID does): a model trained with it is evaluated with it
            (``model.json``), while the reference PID of the comparisons flies its own law without
            it. The PID rises at most 0.038 A/s (full current in about a second).
        lock_penalty_per_speed: extra lock penalty per m/s of aircraft speed at the lock (0, the
            default: none): a lock costs ``lock_penalty + lock_penalty_per_speed * v``.
    """

    control_period: float = 0.01
    substeps: int = 10
    stop_speed: float = 1.0
    lock_slip: float = 0.9
    lock_min_speed: float = 3.0
    max_time: float = 300.0
    runway_length: float = 3000.0
    reference_slip: float = 0.07
    time_scale: float = 60.0
    wear_weight: float = 0.1
    lock_penalty: float = 5.0
    overrun_penalty: float = 1.0
    tire_wear_weight: float = 0.0
    end_of_life_ends_landing: bool = True
    wear_pricing: str = "fixed"
    current_rise_rate: float | None = None
    lock_penalty_per_speed: float = 0.0

    def __post_init__(self) -> None:
        if self.current_rise_rate is not None:
            check_number(self, "current_rise_rate", 0, 1e6, lo_open=True)
        if self.wear_pricing not in WEAR_PRICINGS:
            raise ValueError(f"SimulationParams.wear_pricing must be one of {WEAR_PRICINGS}, got {self.wear_pricing!r}")
        if not isinstance(self.end_of_life_ends_landing, bool):
            raise ValueError(
                f"SimulationParams.end_of_life_ends_landing must be a bool, got {self.end_of_life_ends_landing!r}"
            )
        check_fields(
            self,
            {
                "control_period": (0, 1, "("),
                "substeps": (1, 100_000, "i"),
                "stop_speed": (0, 100, "("),
                "lock_slip": (0, 1, "("),
                "lock_min_speed": (0, 100),
                "max_time": (0, 1e6, "("),
                "runway_length": (0, 1e6, "("),
                "reference_slip": (0, 1),
                "time_scale": (0, 1e9, "("),
                "wear_weight": (0, 1e9),
                "lock_penalty": (0, 1e9),
                "overrun_penalty": (0, 1e9),
                "tire_wear_weight": (0, 1e9),
                "lock_penalty_per_speed": (0, 1e9),
            },
        )
        if self.control_period / self.substeps > 0.005:
            raise ValueError(
                f"SimulationParams: physics step control_period/substeps = {self.control_period / self.substeps:g} s"
                " must be <= 5 ms for stability"
            )


def check_sim_option(name: str, value: Any) -> Any:
    """One :class:`SimulationParams` field given on its own (an env keyword, a training flag):
    ``None`` stays unset; anything else is checked as the field is; returns the clean value."""
    if value is None:
        return None
    if name not in SimulationParams.__dataclass_fields__:
        raise ValueError(f"unknown simulation option {name!r}")
    return getattr(SimulationParams(**{name: value}), name)


WEAR_PRICINGS = ("fixed", "remaining")
"""The wear-cost pricings of :class:`SimulationParams` (``wear_pricing``)."""

WEAR_PRICE_CAP = 20.0
"""The largest remaining-life price: reached with 5 % of the life left."""


def remaining_life_price(gamma0: float, gamma_f: float) -> float:
    """The ``"remaining"`` pricing's multiplier of the wear cost of a landing that starts at
    Archard wear ``gamma0`` (Pa m) on a brake worn out at ``gamma_f``: gamma_f / (gamma_f -
    gamma0), the wear's share of the remaining life over its share of a new brake's life, capped
    at :data:`WEAR_PRICE_CAP` (1 for a new brake)."""
    left = gamma_f - gamma0
    if not left > gamma_f / WEAR_PRICE_CAP:
        return WEAR_PRICE_CAP
    return gamma_f / left


SIM_V1 = SimulationParams(
    time_scale=40.0,
    wear_weight=0.2,
    tire_wear_weight=0.05,
    lock_penalty=4.0,
    overrun_penalty=1.0,
    end_of_life_ends_landing=False,
)
"""The simulation and reward settings of ``AircraftBrake-v1`` (docs/environment.md, "The v1 reward"):
time cost dt/40 s, brake wear 0.2 and tire wear 0.05 per nominal landing of their lives, lock 4,
overrun 1, and a landing that completes when the brake reaches its wear limit."""


@dataclass(frozen=True)
class ModelParams:
    """All physical parameters of the landing model."""

    wheel: WheelParams = field(default_factory=WheelParams)
    aero: AeroParams = field(default_factory=AeroParams)
    thrust: ThrustParams = field(default_factory=ThrustParams)
    actuator: ActuatorParams = field(default_factory=ActuatorParams)
    brake: BrakeParams = field(default_factory=BrakeParams)
    sensors: SensorParams = field(default_factory=SensorParams)

    def __post_init__(self) -> None:
        for name, cls in (
            ("wheel", WheelParams),
            ("aero", AeroParams),
            ("thrust", ThrustParams),
            ("actuator", ActuatorParams),
            ("brake", BrakeParams),
            ("sensors", SensorParams),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"ModelParams.{name} must be a {cls.__name__}, got {getattr(self, name)!r}")
