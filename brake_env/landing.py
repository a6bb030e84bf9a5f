"""The landing model as a plain object: states, inputs, outputs, events (no Gymnasium).

:class:`BrakeCampaign` holds one brake over its life and flies landings on it:

* states: the kernel state vector (position, speeds, tire deflection, pressure,
  delay line) plus the persistent :class:`~brake_env.wear.BrakeState`;
* input: the action in [-1, 1] (servo current, 0 to i_max), held for one control period;
* outputs: the BCU observation (noisy v_ref, omega, P_b) and the true states;
* events: stopped, wheel locked, end of brake life, time limit.

All randomness comes from the generator passed to :meth:`BrakeCampaign.begin_landing`,
consumed in a fixed order: scenario index (only if not fixed), per-landing mu_b
scatter, then sensor noise in blocks of ``NOISE_BLOCK`` x 3 standard normals.
The Gym env, the compiled fast path and the vector env all follow this order,
which is what makes their trajectories identical.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kernels as K
from .cost import COST, COST_WEIGHTS
from .faults import NO_FAULTS, FaultSet
from .model import pack_params, validate_sim
from .params import SCENARIOS, ModelParams, Scenario, SimulationParams
from .splits import family_of
from .tire import tire_wear_of
from .wear import MAX_LANDINGS, BrakeState, DegradationProfile, calibration, landing_mu_level, profile

NOISE_BLOCK = 256
"""Control steps of sensor noise drawn at a time."""

INTERRUPTED = len(K.STATUS_NAMES)
"""Status of a landing cut short from outside (a reset mid-landing); never returned by the kernels."""

END_REASONS = (*K.STATUS_NAMES, "interrupted")
"""Name of every landing status, indexed by status code."""


def check_can_fly(brake: BrakeState, cut: bool = False) -> None:
    """``ValueError`` if one more landing of ``brake`` (after the running one, if ``cut``: it is
    booked first) would take a counter of its record past :data:`~brake_env.wear.MAX_LANDINGS`
    (landings, the tire's landings, tire replacements): a landing must never fail at its end."""
    n = brake.landings + int(cut)
    if n >= MAX_LANDINGS:
        raise ValueError(
            f"the brake has flown {n:,} landings, the most a brake state records "
            f"({MAX_LANDINGS:,}): install a new brake (reset(seed=...) or options['brake_state'])"
        )
    if brake.tire_worn_out and brake.tire_replacements >= MAX_LANDINGS:
        raise ValueError(f"the brake's record counts {brake.tire_replacements:,} tire replacements, the most it holds")
    if not brake.tire_worn_out and brake.tire_landings + int(cut) >= MAX_LANDINGS:
        raise ValueError(
            f"the tire has flown {brake.tire_landings + int(cut):,} landings, the most a brake state records "
            f"({MAX_LANDINGS:,}): install a new brake or tire"
        )


def nominal_gamma_per_landing() -> float:
    """gamma_f divided by the calibrated nominal life: the reward's wear unit, Pa m."""
    cal = calibration()
    return float(cal["gamma_f"]) / float(cal["target_nominal_life"])


@dataclass
class LandingRandoms:
    """The per-landing random draws."""

    scenario: Scenario
    scatter: float


def draw_landing(rng: np.random.Generator, scenario: Scenario | None, split=None) -> LandingRandoms:
    """Draw the landing-level randoms in the documented order (``split``: a
    :class:`~brake_env.splits.ScenarioSplit` to draw the scenario from instead of the 32-scenario pool)."""
    if scenario is None:
        scenario = SCENARIOS[int(rng.integers(len(SCENARIOS)))] if split is None else split.draw(rng)
    return LandingRandoms(scenario, float(rng.standard_normal()))


@dataclass
class BrakeCampaign:
    """One brake flown landing after landing (see the module docstring)."""

    model: ModelParams = field(default_factory=ModelParams)
    sim: SimulationParams = field(default_factory=SimulationParams)
    brake: BrakeState = field(default_factory=BrakeState.new)
    degradation: DegradationProfile = field(default_factory=lambda: profile("nominal"))
    split: Any = None
    """A :class:`~brake_env.splits.ScenarioSplit` drawing the scenarios not fixed (None: the 32-scenario pool)."""
    faults: FaultSet = NO_FAULTS
    """The faults of :mod:`brake_env.faults` acting on this wheel (each on its landings)."""

    def __post_init__(self) -> None:
        validate_sim(self.sim)
        self.state = np.zeros(K.N_STATE)
        self.params = np.zeros(K.N_PARAMS)
        self.obs = np.zeros(K.N_OBS, dtype=np.float32)
        self.noise = np.zeros((NOISE_BLOCK, 3))
        self.row = 0
        self.scenario: Scenario = SCENARIOS[0]
        self.status = K.RUNNING
        self.reward_sum = 0.0
        self.gamma_ref = nominal_gamma_per_landing()
        self.last_measurement = (0.0, 0.0, 0.0)
        self.last_cost = 0.0
        """The safety cost of the last :meth:`step` (:data:`brake_env.cost.COST`'s weights)."""
        self.in_landing = False
        self.tire_replaced = False
        # pack once now, so that settings the kernels cannot honour fail at construction
        pack_params(
            SCENARIOS[0],
            self.model,
            self.sim,
            mu_level=0.4,
            wear_multiplier=1.0,
            gamma0=0.0,
            gamma_f=1.0,
            gamma_ref=1.0,
            out=self.params,
        )
        self.check_faults(self.faults, self.degradation)

    def check_faults(self, faults: FaultSet, degradation: DegradationProfile | str | None = None) -> None:
        """``ValueError`` unless ``faults`` can act on this campaign's landings: with its physics
        settings (:meth:`FaultSet.check_params`) and, if given, the degradation profile (a profile
        with its own fault cannot take ``accelerated_wear``). Nothing changes: call it before
        installing them."""
        if not isinstance(faults, FaultSet):
            raise ValueError(f"faults must be a FaultSet (brake_env.faults.parse_faults), got {faults!r}")
        if degradation is not None:
            faults.degradation(profile(degradation))
        if faults:  # (on a fresh vector: a vector env's campaigns use rows of its batch arrays)
            p = pack_params(
                SCENARIOS[0], self.model, self.sim, mu_level=0.4, wear_multiplier=1.0, gamma0=0.0, gamma_f=1.0,
                gamma_ref=1.0,
            )  # fmt: skip
            faults.check_params(p)

    # ---- landing life cycle -------------------------------------------------------
    def begin_landing(self, rng: np.random.Generator, scenario: Scenario | None = None) -> np.ndarray:
        """Touchdown of the next landing; returns the first observation (a view)."""
        if self.brake.worn_out:
            raise RuntimeError("the brake is worn out: install a new BrakeState first")
        check_can_fly(self.brake)
        brake, in_landing = self.brake, self.in_landing
        try:
            return self._begin_landing(rng, scenario)
        except Exception:  # (faults installed by hand that the kernels cannot fly): the brake as it was
            self.brake, self.in_landing = brake, in_landing
            raise

    def _begin_landing(self, rng: np.random.Generator, scenario: Scenario | None) -> np.ndarray:
        self.tire_replaced = self.brake.tire_worn_out
        if self.tire_replaced:  # a worn tire is changed before the next landing
            self.brake = self.brake.with_new_tire()
        draws = draw_landing(rng, scenario, self.split)
        self.scenario = draws.scenario
        landing = self.brake.landings + 1
        self.rng = rng
        self.noise[:] = rng.standard_normal((NOISE_BLOCK, 3))  # (packing draws nothing: same order)
        deg = self.wear_profile()
        mu_level = landing_mu_level(self.model.brake, self.brake, deg, draws.scatter)
        key = 0
        if self.faults:
            key = int(self.noise[0, 0:1].view(np.uint64)[0]) & ((1 << 53) - 1)  # the faults' random key
            mu_level *= self.faults.mu_factor(landing, key)
        if mu_level < 0.0:  # (a fault's friction drop beyond the level: no friction, never a negative one)
            mu_level = 0.0
        pack_params(
            self.scenario,
            self.model,
            self.sim,
            mu_level=mu_level,
            wear_multiplier=deg.wear_rate(landing),
            gamma0=self.brake.gamma,
            gamma_f=self.brake.gamma_f,
            gamma_ref=self.gamma_ref,
            out=self.params,
        )
        if self.faults:
            self.faults.pack(self.params, landing, key)
        K.init_state(self.state, self.params)
        self.row = 0
        self.status = K.RUNNING
        self.reward_sum = 0.0
        self.last_measurement = K.observe(self.state, self.params, self.noise[0], self.obs)
        self.row = 1
        self.in_landing = True
        return self.obs

    def wear_profile(self) -> DegradationProfile:
        """The degradation acting on the brake: the profile's, or an accelerated_wear fault's."""
        return self.faults.degradation(self.degradation) if self.faults else self.degradation

    def active_faults(self) -> list[str]:
        """Names of the faults acting on the current landing."""
        landing = self.brake.landings + (1 if self.in_landing else 0)
        return [f.registry_name() for f in self.faults.active(landing)] if self.faults else []

    def refill_noise(self) -> None:
        """Draw the next noise block if the current one is used up."""
        if self.row == NOISE_BLOCK:
            self.noise[:] = self.rng.standard_normal((NOISE_BLOCK, 3))
            self.row = 0

    def next_noise(self) -> np.ndarray:
        """The noise row of the next control step, refilling the block when used up."""
        self.refill_noise()
        row = self.noise[self.row]
        self.row += 1
        return row

    def step(self, a: float) -> tuple[float, int]:
        """One control period with action ``a`` (finite float); returns (reward, status). The step's
        safety cost (:mod:`brake_env.cost`) is then ``last_cost``."""
        self.refill_noise()
        row = self.row
        self.row = row + 1
        r, status, vm, wm, pm, self.last_cost = K.control_step_noise(self.state, self.params, a, self.noise, row,
                                                                      self.obs, COST_WEIGHTS)  # fmt: skip
        self.last_measurement = (vm, wm, pm)
        self.reward_sum += r
        self.status = status
        if status != K.RUNNING:
            self.finish_landing()
        return r, status

    def finish_landing(self) -> None:
        """Carry the landing's brake and tire wear into the persistent brake state."""
        s = self.state
        self.brake = self.brake.after_landing(
            s[K.S_GAMMA],
            s[K.S_ENERGY],
            interrupted=self.status == INTERRUPTED,
            d_tire=tire_wear_of(s[K.S_TIRE_E]),
            lock_event=self.lock_event(),
        )
        self.in_landing = False

    def lock_event(self) -> bool:
        """The wheel locked in this landing: a lock that ended it, or a wheel standing still below
        the lock speed (a flat-spot risk for the tire either way)."""
        return self.status == K.LOCKED or bool(self.state[K.S_WHEEL_STOP_T] > 0.0)

    def interrupt_landing(self) -> dict[str, Any] | None:
        """Cut the running landing short (a reset before it ended); returns its summary, or None.

        A brake does not un-wear: the wear and energy of the landing so far go into the brake
        state, which counts it as a landing and as an interrupted one.
        """
        if not self.in_landing:
            return None
        self.status = INTERRUPTED
        self.finish_landing()
        return self.summary()

    # ---- outputs --------------------------------------------------------------------
    # what wrappers and lifetime tools read at each control instant, without the kernel layout
    @property
    def time(self) -> float:
        """Time since touchdown of the current control instant, s."""
        return float(self.state[K.S_T])

    @property
    def current(self) -> float:
        """Servo-valve current applied in the last control step, A (0 at touchdown)."""
        return float(self.state[K.S_CURRENT])

    @property
    def brake_torque(self) -> float:
        """True brake torque at the end of the last control step, N m (simulator truth)."""
        return float(self.state[K.S_TB])

    @property
    def gamma_increment(self) -> float:
        """True wear increment gamma of the current (or last) landing so far, Pa m."""
        return float(self.state[K.S_GAMMA])

    def true_state(self) -> dict[str, float]:
        """Simulator truth at the current control instant (never part of an observation)."""
        s = self.state
        return {
            "position_m": float(s[K.S_X]),
            "speed_mps": float(s[K.S_V]),
            "wheel_speed_radps": float(s[K.S_W]),
            "slip": float(s[K.S_SLIP]),
            "pressure_Pa": float(s[K.S_P]),
            "brake_torque_Nm": float(s[K.S_TB]),
            "mu_b": float(s[K.S_MUB]),
            "vertical_load_N": float(s[K.S_FZ]),
            "gamma": float(self.brake.gamma if self.status != K.RUNNING else self.brake.gamma + s[K.S_GAMMA]),
        }

    def summary(self) -> dict[str, Any]:
        """Landing summary (valid once the landing ended)."""
        s = self.state
        n = max(s[K.S_SLIP_N], 1.0)
        costs = self.cost_terms()
        return {
            "scenario": self.scenario.name,
            "config": self.scenario.config.name,
            "runway": self.scenario.runway.name,
            "landing": int(self.brake.landings),
            "profile": self.degradation.name,
            "faults": [f.registry_name() for f in self.faults.active(self.brake.landings)] if self.faults else [],
            "end_reason": END_REASONS[self.status],
            "stopped": self.status == K.STOPPED,
            "locked": self.status == K.LOCKED,
            "stopping_distance_m": float(s[K.S_X]),
            "stopping_time_s": float(s[K.S_T]),
            "slip_rmse": float(np.sqrt(s[K.S_SLIP_SQ] / n)),
            "peak_slip": float(s[K.S_PEAK_SLIP]),
            "brake_energy_J": float(s[K.S_ENERGY]),
            "tire_energy_J": float(s[K.S_TIRE_E]),
            "time_above_high_slip_s": float(s[K.S_HIGH_SLIP_T]),
            "wheel_stopped_s": float(s[K.S_WHEEL_STOP_T]),
            "low_speed_lock": bool(s[K.S_WHEEL_STOP_T] > 0.0) and self.status != K.LOCKED,
            "tire_wear": tire_wear_of(s[K.S_TIRE_E]),
            "tire_wear_cumulative": float(self.brake.tire_wear),
            "lock_event": self.lock_event(),
            "end_of_life": bool(self.brake.worn_out),
            "family": family_of(self.scenario.runway.name),
            "wear_gamma": float(s[K.S_GAMMA]),
            "archard_gamma_healthy_rate": float(s[K.S_ARCHARD]),
            "cumulative_gamma": float(self.brake.gamma),
            "cumulative_energy_J": float(self.brake.energy),
            "rul_true": float(self.brake.rul),
            "mu_b_level": float(self.params[K.P_MUB]),
            "overrun": bool(s[K.S_OVERRUN] > 0.0),
            "interrupted": self.status == INTERRUPTED,
            "return": float(self.reward_sum),
            "reward_terms": self.reward_terms(),
            "cost": sum(costs.values()),
            "cost_terms": costs,
        }

    def cost_terms(self) -> dict[str, float]:
        """The landing's safety cost split into its parts (:data:`brake_env.cost.COST`: lock, overrun,
        high_slip = seconds above slip 0.3); they sum to the summary's ``cost``, the sum of the
        landing's step costs ``info["cost"]`` up to rounding."""
        s = self.state
        return COST.landing_terms(self.status == K.LOCKED, bool(s[K.S_OVERRUN] > 0.0), float(s[K.S_HIGH_SLIP_T]))

    def reward_terms(self) -> dict[str, float]:
        """The landing's return split into the reward's terms (they sum to ``return`` up to rounding):
        progress (v0 - v_end)/v0, time -t/t_ref, brake wear -w_b gamma/gamma_ref, tire wear
        -w_t E_tire/E_ref, lock (its speed part included), overrun."""
        s, p = self.state, self.params
        locked = self.status == K.LOCKED
        return {
            "progress": float((p[K.P_V0] - s[K.S_V]) / p[K.P_V0]) if s[K.S_STEPS] > 0 else 0.0,
            "time": -float(s[K.S_STEPS] * p[K.P_NSUB] * p[K.P_DT] / p[K.P_TREF]),
            "brake_wear": -float(p[K.P_WWEAR] * s[K.S_GAMMA] / p[K.P_GREF]),
            "tire_wear": -float(p[K.P_WTIRE] * s[K.S_TIRE_E] / p[K.P_TIRE_EREF]),
            "lock": -float(p[K.P_CLOCK] + p[K.P_CLOCK_V] * s[K.S_V]) if locked else 0.0,
            "overrun": -float(p[K.P_COVERRUN]) if s[K.S_OVERRUN] > 0.0 else 0.0,
        }
