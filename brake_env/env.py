"""Gymnasium environment of one aircraft landing on a brake that wears across landings."""

from __future__ import annotations

import math
import numbers
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import kernels as K
from .faults import parse_faults
from .landing import BrakeCampaign, check_can_fly
from .params import CONFIGS, SIM_V1, ModelParams, Scenario, SimulationParams, check_number, get_scenario
from .splits import ScenarioSplit, get_split
from .wear import PROFILE_NAMES, BrakeState, profile

RESET_OPTION_KEYS = frozenset({"scenario", "profile", "brake_state", "wear_fraction", "faults"})

VERSIONS = (0, 1)
HISTORY_V1 = 4
"""BCU samples in a v1 observation: frame stacking was what made direct-mode PPO brake at all on
v0 (29/32 landings stopped with 4 stacked frames against 0/32 without, same settings)."""
MAX_HISTORY = 64
SIM_KEYWORDS = (
    "control_period", "substeps", "wear_weight", "wear_pricing", "current_rise_rate", "lock_penalty_per_speed",
    "lock_min_speed", "lock_slip",
)  # fmt: skip
"""The constructor keywords that override a field of ``sim`` (:class:`SimulationParams`; None: keep it)."""


class AircraftBrakeEnv(gym.Env):
    """
    ## Description

    Anti-skid braking of a trainer aircraft's main wheel, from touchdown to
    standstill: the single-wheel longitudinal model of Mendoza Lopetegui et al.
    (runway friction by Burckhardt, tire vertical spring-damper and loaded
    radius, lift, drag, residual idle thrust) with an electro-hydraulic brake
    actuator (servo current -> nonlinear gain -> delay -> second-order pressure
    -> torque K_b mu_b P_b). One episode is one landing; the brake's wear
    (Archard metric gamma, landings, cumulative energy) and the tire's tread wear
    **persist across episodes** until they are worn out, and the brake friction
    mu_b, hidden from the agent, moves as the brake wears.

    Two versions are registered: `brake_env/AircraftBrake-v1` (`version=1`), the learning
    task, and `brake_env/AircraftBrake-v0` (`version=0`), kept bit-identical so that v0
    results stay reproducible. They share the physics; v1 changes the reward, the end of
    life, the observation and the training scenarios (see Version History).

    ## Action Space

    `Box(-1, 1, (1,), float32)`: the servo-valve current, mapped linearly from
    -1 (0 A, brake released) to +1 (i_max = 40 mA). Out-of-range values are
    **clipped** to [-1, 1]; NaN or infinite values raise `ValueError` and leave
    the state untouched. A scalar or any array of one element is accepted.

    ## Observation Space

    `Box(low, high, (5 k,), float32)`: the last k = `history` samples of what the brake
    control unit measures, oldest first (k = 4 in v1, 1 in v0; at touchdown the first sample
    is repeated k times). One sample, with sensor noise (std 0.05 m/s, 0.2 rad/s, 0.5 bar),
    clipped to the bounds:

    | Num | Observation                                         | Min  | Max |
    |-----|-----------------------------------------------------|------|-----|
    | 0   | reference ground speed v_ref / 60 m/s               | 0    | 1.5 |
    | 1   | wheel linear speed omega r_est / 60 m/s             | 0    | 1.5 |
    | 2   | measured slip 1 - omega r_est / max(v_ref, v_stop)  | -1   | 1   |
    | 3   | brake pressure P_b / P_max (P_max = 200 bar)        | -0.2 | 1.2 |
    | 4   | action applied over the last control period         | -1   | 1   |

    Entry 5 j + n is sample j's entry n (j = k - 1 the newest). r_est = r_bar -
    (m_eq g - F_lift(v_ref))/k_z is the loaded rolling radius the BCU computes from the
    configuration and the measured speed. True torque, mu_b, wear and slip are never
    observed; they are in `info`. The PID wrappers (slip and residual modes) append the
    PID's integrator and derivative term in v1.

    ## Rewards

    Per control step, with the weights of `SimulationParams` (v1 `SIM_V1` / v0 defaults):

    | term       | per step                             | v1 weight    | v0 weight | per PID landing (v1)  |
    |------------|--------------------------------------|--------------|-----------|-----------------------|
    | progress   | + dv / v0                            | 1            | 1         | +0.98                 |
    | time       | - dt / t_ref                         | t_ref = 40 s | 60 s      | -0.17 (dry) -3.1 (ice) |
    | brake wear | - w_b d_gamma / gamma_ref            | w_b = 0.2    | 0.1       | -0.21                 |
    | tire wear  | - w_t dE_tire / E_ref                | w_t = 0.05   | 0         | -0.05                 |
    | lock       | - c_lock on the step the wheel locks | 4            | 5         | 0 (the PID never locks) |
    | lock speed | - c_v v_a on that step (`lock_penalty_per_speed`) | 0 | 0      | 0                     |
    | overrun    | - c_over once, passing 3000 m        | 1            | 1         | -0.03 (heavy/ice)     |

    dv is the speed lost in the step: progress is a **plain per-step term**, not
    potential-based shaping; its undiscounted sum is (v0 - v_end)/v0, the same ~1 for every
    landing that stops, so the undiscounted return ranks stopped landings by time and wear,
    while a discounting agent is paid for decelerating early. gamma_ref is the Archard wear
    and E_ref (`brake_env.tire`) the tire slip energy of an average nominal PID landing, so
    each wear term is "landings of that part's life" times its weight. The v1 weights make
    skidding past the friction peak cost more than the brake wear it saves (on ice a slip
    reference of 0.3 or 0.5 scores below 0.1, on snow 0.2 below 0.07) while slip up to a
    runway's peak keeps paying where it shortens the stop (dry cobblestone: 0.3 beats the
    PID's 0.07), and make releasing the brake or locking the wheel cost more than braking.
    `info["landing"]["reward_terms"]` splits every landing's return into these terms;
    `brake report rewards` prints their means per runway family.

    The brake-wear weight is the same at every age (`wear_pricing="fixed"`): the wear of a
    landing costs as much on a new brake as on a worn one, so the reward gives an agent no reason
    to brake differently as its brake ages. `wear_pricing="remaining"` prices the wear by the
    remaining life: w_b is multiplied, for the whole landing, by gamma_f / (gamma_f - gamma_0)
    at its touchdown (1 on a new brake, 2 at half life, 10 at 90 %, at most 20), the landing's
    wear as a share of what is left of the brake rather than of a new one. The env's dynamics,
    observation and the other terms are unchanged.

    Safety cost (constrained RL, the Safety-Gymnasium convention): besides the reward, every
    step's `info["cost"]` (float >= 0, :mod:`brake_env.cost`, weights `COST`) is 1 on the step
    the wheel locks, 1 on the step the aircraft passes the runway end, plus dt_ctrl / 1 s on each
    control step with the true slip above 0.3: a landing costs its locks + overruns + seconds
    above slip 0.3 (`info["landing"]["cost"]`, parts in `"cost_terms"`). It is derived from the
    state the env keeps; the reward is unchanged (`train.lagrangian` trains on it).

    ## Starting State

    Touchdown of a scenario (configuration x runway): speed the configuration's touchdown
    speed, wheel free rolling, tire at its vertical equilibrium with lift, brake released.
    The scenario is drawn by `np_random` at every reset unless fixed: v0 draws uniformly
    from the paper's 32 scenarios; v1 draws from its training split (`split`, default
    `"v1"`, :mod:`brake_env.splits`): aircraft mass uniform over Table 1's range with the
    touchdown speed following it, runway friction between two neighbouring Burckhardt
    sets, families weighted to an equal share of training steps, so that no training
    landing equals one of the 32 test scenarios. The mu_b level of the landing is the
    nominal trend at the current wear, minus the fault's extra fall (faulty profile, after
    landing 50), plus a per-landing scatter.

    Persistent wear and `reset`:

    * `reset(seed=s)` starts a **new campaign**: the generator is reseeded and a
      brand-new brake and tire are installed (or `options["brake_state"]`);
    * `reset()` without a seed **continues** with the worn brake; if the brake
      reached end of life, a new one is installed and `info["brake_replaced"]`
      is True; a worn-out tire is replaced the same way (`info["tire_replaced"]`, v1);
    * a landing cut short (a reset before it ended: truncation by a wrapper
      such as `TimeLimit`, `reset()` mid-landing, a vector env's `reset_mask`)
      still wore the brake: its wear and energy go into the brake state, which
      counts it in `landings` and in `interrupted`; the reset's
      `info["interrupted_landing"]` holds its summary (`end_reason`
      `"interrupted"`). Wear is monotone over any sequence of calls. With
      `reset(seed=s)` the cut landing goes to the old brake, which is then
      replaced by the new campaign's;
    * `seed`: a non-negative `int` or NumPy integer;
    * `options`: `"scenario"` (name `"heavy/ice"`, index 0-31, or a
      (config, runway) pair; for this landing only), `"profile"` (`"nominal"` or
      `"faulty"`, applies to the brake installed at this reset or from now on),
      `"brake_state"` (a `BrakeState`, its dict, or a path to its JSON file),
      `"wear_fraction"` (w in [0, 1): install a brake w of the way through a nominal life,
      `BrakeState.at_wear_fraction`: gamma = w gamma_f, so mu_b follows its trend, with the
      landings, energy and tire of an average nominal history), `"faults"` (a
      `brake_env.faults` spec acting on this wheel from now on, None to clear; a
      `brake_state` that records faults brings them). Unknown keys, or both
      `brake_state` and `wear_fraction`, raise `ValueError`.

    ## Episode End

    * terminated, `end_reason="stopped"`: v_a <= 1 m/s (`stop_speed`);
    * terminated, `"locked"`: true slip >= 0.9 (`lock_slip`) while v_a > 3 m/s (`lock_min_speed`);
    * v0 only: terminated, `"end_of_life"`: the brake's gamma reached gamma_f, mid-roll. In
      v1 the landing in which the brake passes its wear limit completes (stopped, locked or
      time limit) and `info["landing"]["end_of_life"]` is True; the brake is replaced at the
      next reset. v1 landings end only stopped, locked or at the time limit;
    * truncated, `"time_limit"`: 300 s (`max_time`) of simulated time.

    A lock ends the landing with its cost 1 on that step; an overrun does not end it (cost 1 once).

    `info`: every `info`, at a reset and at every step, holds the same six keys:
    `"scenario"` (name of the landing's scenario), `"landing_number"` (1-based index of the
    landing on this brake), `"brake_replaced"` and `"tire_replaced"` (a new brake, a new tire
    was installed at this reset because the old one was worn out; always False on a step),
    `"end_reason"` (`"running"` at a reset and until the landing ends) and `"cost"` (the step's
    safety cost, see Rewards; 0.0 at a reset). Events add keys:
    a reset's `"faults"` (the faults acting on this landing, when any are installed) and
    `"interrupted_landing"`; the last step's `"landing"` (stopping distance and time,
    slip RMSE about `reference_slip`, peak slip, lock flag, brake energy, tire slip
    energy (`tire_energy_J`, the integral of F_x (v_a - omega r): what the tire dissipates),
    tread wear (`tire_wear`, fraction of the tread; `tire_wear_cumulative`), `lock_event`
    (the wheel locked, above or below the lock speed: a flat-spot risk counted in the
    tire's `tire_locks`), `end_of_life`, time
    with the slip above 0.3 (`time_above_high_slip_s`), time with the wheel standing still while
    the aircraft rolls (`wheel_stopped_s`; `low_speed_lock` when that happened below the lock
    speed, where no lock ends the landing), wear
    increment, cumulative gamma, true RUL, `reward_terms`, safety `cost` and `cost_terms`,
    scenario, runway `family`, ...),
    `"true_state"` and `"brake_state"` (dict); with `true_state_info=True` every reset and
    step carries `"true_state"`.

    With `fixed_info=True` every `info` has exactly the same structure (the six keys and
    `"true_state"`, nothing else), which is what `minari.DataCollector(env,
    record_infos=True)` needs to record the infos; the event keys are left out (the landing's
    summary is `env.unwrapped.campaign.summary()` once it ended, the brake state
    `env.unwrapped.brake_state`). `brake dataset` writes Minari datasets from the batched
    kernels directly (docs/datasets.md).

    ## Arguments

    * `version`: 1 (the learning task, `AircraftBrake-v1`) or 0 (default of the class, v0).
    * `history`: BCU samples per observation, 1 to 64 (default 4 in v1, 1 in v0).
    * `split`: training scenarios of a `reset` that does not fix one: a split name
      (`"paper32"`, `"v1"`, `"v1-unseen-runways"`, `"v1-unseen-heavy"`, `"v1-mass-ends"`) or a
      `brake_env.splits.ScenarioSplit` (default `"v1"` in v1, the 32-scenario pool in v0).
    * `scenario`: fix the scenario of every landing (default: drawn).
    * `profile`: degradation profile `"nominal"` (default) or `"faulty"`.
    * `sim`: `SimulationParams` (control period 0.01 s, `substeps` 10, reward
      weights, time limit, ...; default `SIM_V1` in v1); `control_period` and `substeps`
      are also accepted as keywords, as are `wear_weight`, `wear_pricing`, `current_rise_rate`,
      `lock_penalty_per_speed`, `lock_min_speed` and `lock_slip`.
    * `wear_pricing`: `"fixed"` (default, v0 and v1: the wear cost per nominal landing of wear
      is the same at every age) or `"remaining"` (priced by the remaining life: the landing's
      wear cost times gamma_f / (gamma_f - gamma_0) at touchdown, at most 20; see Rewards).
    * `current_rise_rate`: an apply-rate limit of the servo current, A/s (default `None`: none).
      Each control period's current is at most `current_rise_rate * control_period` above the
      last one; releasing is never limited. Observation entry 4 is then the current applied, and
      the clipped action the agent asked for is in no observation. The PID rises at most 0.038 A/s.
    * `lock_penalty_per_speed`: a lock costs `lock_penalty + lock_penalty_per_speed * v_a` at the
      aircraft speed v_a (m/s) of the lock (default 0: the same at every speed).
    * `lock_min_speed`, `lock_slip`: the lock criterion, a true slip of at least `lock_slip`
      (default 0.9, in (0, 1]) while v_a > `lock_min_speed` (m/s, default 3). A stricter criterion
      in training (`brake train --lock-min-speed`, `--lock-slip`) ends and charges landings that
      the task would not count as locked; the task, its validation and its test keep the defaults.
    * `model`: `ModelParams` (aircraft, tire, aero, actuator, brake, sensors).
    * `render_mode`: `"rgb_array"` (matplotlib figure of speeds, slip, pressure: `render()` returns
      it as an (H, W, 3) uint8 array) or `"human"` (the same figure in a live matplotlib window,
      drawn by `reset` and `step` themselves every `render_every` steps and paced by `plt.pause`
      to play the landing in real time; `render()` returns None. Under a non-interactive backend,
      `MPLBACKEND=Agg`, the frames are drawn off screen and nothing is shown). `metadata["render_fps"]`
      is one frame per control step (100), so `gymnasium.wrappers.RecordVideo` plays a landing in
      real time.
    * `render_every`: draw a new frame every this many control steps (default 5; the frames in
      between repeat the last one, which keeps a video of a landing to a few seconds of work; a
      video of one frame per drawing plays in real time at `render_fps / render_every` frames per
      second).
    * `true_state_info`: put the true state into every step's `info`.
    * `faults`: faults of the sensors, actuator, brake or runway (`brake_env.faults`: a name
      spec such as `"pressure_bias:bias=1e5,onset_landing=41,end_landing=50"`, a list of
      dicts, a `FaultSet`, or `"@file.json"`); each acts on its landings, recorded in
      `info["landing"]["faults"]` and the brake state. Default: none.
    * `fixed_info`: the same `info` structure at every reset and step (see Episode End).

    ## Version History

    * unreleased (both versions): every reset and step `info` holds `scenario`, `landing_number`,
      `brake_replaced`, `tire_replaced`, `end_reason` (v0's reset info gains `tire_replaced`,
      steps the landing's keys) and the safety `cost` (the landing summary `cost`, `cost_terms`);
      `fixed_info`; `render_mode="human"` (a live window); the `wear_pricing` option (default
      `"fixed"`); the `current_rise_rate` and `lock_penalty_per_speed` options (default: off);
      the `lock_min_speed` and `lock_slip` keywords (default: the task's 3 m/s and 0.9).
      Trajectories and rewards unchanged.
    * 0.4 (both versions): faults and brake states are checked whole at construction and
      reset, before anything changes; a simulated sensor fault never stops the monitor.
      Trajectories unchanged (CHANGELOG.md).
    * 0.3 (both versions): `faults` (the fault library); without faults every
      trajectory is unchanged. Brake-state version 4 records them.
    * v1 (0.2): the learning task. Tire tread wear (abrasion law on the tire slip energy, 250 PID
      landings per tire, persisted in brake-state version 3, lock events counted); the reward
      above (time 40 s, brake wear 0.2, tire wear 0.05, lock 4) in which skidding does not
      pay; end of life at the end of the landing; `history` 4; randomized training
      scenarios with named train/test splits (`split`); `tire_replaced` in the reset info.
    * v0 (0.1): initial version. Since 0.2: a landing cut short by a reset still wears the brake
      (`interrupted` in the brake state); `render_fps` 100 and `render_every`; the landing
      summary reports tire slip energy, tread wear and lock events (its trajectories and
      rewards are unchanged).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(
        self,
        scenario: int | str | Scenario | None = None,
        profile: str = "nominal",
        sim: SimulationParams | None = None,
        model: ModelParams | None = None,
        render_mode: str | None = None,
        true_state_info: bool = False,
        control_period: float | None = None,
        substeps: int | None = None,
        wear_weight: float | None = None,
        render_every: int = 5,
        version: int = 0,
        history: int | None = None,
        split: str | ScenarioSplit | None = None,
        faults: Any = None,
        fixed_info: bool = False,
        wear_pricing: str | None = None,
        current_rise_rate: float | None = None,
        lock_penalty_per_speed: float | None = None,
        lock_min_speed: float | None = None,
        lock_slip: float | None = None,
    ):
        if isinstance(version, bool) or version not in VERSIONS:
            raise ValueError(f"version must be one of {VERSIONS}, got {version!r}")
        self.version = int(version)
        if history is None:
            history = HISTORY_V1 if self.version >= 1 else 1
        self.history = int(check_number(self, "history", 1, MAX_HISTORY, integer=True, value=history))
        if split is None and self.version >= 1:
            split = "v1"
        self.split = None if split is None else get_split(split)
        sim = sim or (SIM_V1 if self.version >= 1 else SimulationParams())
        given = locals()
        overrides = {k: given[k] for k in SIM_KEYWORDS if given[k] is not None}
        if overrides:
            from dataclasses import replace

            sim = replace(sim, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self._check_profile(profile)
        self.fixed_scenario = None if scenario is None else get_scenario(scenario)
        self.profile_name = profile
        self.render_mode = render_mode
        self.render_every = int(check_number(self, "render_every", 1, 10_000, integer=True, value=render_every))
        self.true_state_info = _flag("true_state_info", true_state_info)
        self.fixed_info = _flag("fixed_info", fixed_info)
        self._landing_info: dict[str, Any] = {}
        fault_set = parse_faults(faults)
        fault_set.degradation(_profile(profile))  # a profile with its own fault cannot take accelerated_wear
        self.campaign = BrakeCampaign(
            model or ModelParams(),
            sim,
            BrakeState.new(profile),
            _profile(profile),
            split=self.split,
            faults=fault_set,
        )
        self.sim = self.campaign.sim
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        k = self.history
        self.observation_space = spaces.Box(np.tile(K.OBS_LOW, k), np.tile(K.OBS_HIGH, k), (K.N_OBS * k,), np.float32)
        self._stack = np.zeros(K.N_OBS * k, dtype=np.float32)
        # one frame per control step in real time (RecordVideo plays a landing in its own duration)
        self.metadata = {**type(self).metadata, "render_fps": max(1, round(1.0 / self.sim.control_period))}
        self._history: list[tuple[float, ...]] = []
        self._renderer = None
        self._frame = None
        self._frame_len = 0
        self._window = None  # (render_mode="human": brake_env.render.LiveWindow)
        self._needs_reset = True

    # ------------------------------------------------------------------------------
    @staticmethod
    def _check_profile(name: str) -> None:
        if name not in PROFILE_NAMES:
            raise ValueError(f"unknown degradation profile {name!r}; expected one of {PROFILE_NAMES}")

    @property
    def brake_state(self) -> BrakeState:
        """The persistent brake state (immutable snapshot)."""
        return self.campaign.brake

    @property
    def scenario(self) -> Scenario:
        """Scenario of the current landing."""
        return self.campaign.scenario

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        options = dict(options or {})
        unknown = set(options) - RESET_OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid keys are {sorted(RESET_OPTION_KEYS)}")
        # validate everything before touching any state
        scenario = get_scenario(options["scenario"]) if options.get("scenario") is not None else self.fixed_scenario
        prof_name = options.get("profile", self.profile_name)
        self._check_profile(prof_name)
        new_brake = _brake_from_option(options["brake_state"]) if options.get("brake_state") is not None else None
        if options.get("wear_fraction") is not None:
            if new_brake is not None:
                raise ValueError("options 'brake_state' and 'wear_fraction' both install a brake: give one")
            new_brake = BrakeState.at_wear_fraction(options["wear_fraction"], prof_name)
        seed = _seed_value(seed)
        faults = None
        if "faults" in options:
            faults = parse_faults(options["faults"])
        elif new_brake is not None and new_brake.faults:
            faults = parse_faults(new_brake.faults)  # a saved brake brings its wheel's faults
        camp = self.campaign
        # the brake that will fly, its profile and faults: all checked before the running landing is booked
        if new_brake is not None:
            flying, flying_profile = new_brake, options.get("profile", new_brake.profile)
        elif seed is not None or prof_name != camp.degradation.name:
            flying, flying_profile = None, prof_name  # (a new brake)
        else:
            flying, flying_profile = camp.brake, camp.degradation
        camp.check_faults(faults if faults is not None else camp.faults, flying_profile)
        if flying is not None and not flying.worn_out:  # (a worn-out brake is replaced by a new one)
            check_can_fly(flying, cut=flying is camp.brake and camp.in_landing)

        cut = camp.interrupt_landing()  # a landing cut short still wore the brake
        saved = (camp.brake, camp.degradation, self.profile_name, self._np_random, self._np_random_seed, camp.faults)
        try:
            super().reset(seed=seed)
            if faults is not None:
                camp.faults = faults
            replaced = False
            if seed is not None or new_brake is not None or prof_name != camp.degradation.name:
                camp.brake = new_brake if new_brake is not None else BrakeState.new(prof_name)
                if new_brake is not None and "profile" in options:
                    from dataclasses import replace

                    camp.brake = replace(camp.brake, profile=prof_name, faults=camp.faults.spec)
                camp.degradation = _profile(camp.brake.profile)
                self.profile_name = camp.brake.profile
            if camp.brake.worn_out:
                camp.brake = BrakeState.new(self.profile_name)
                replaced = True
            if camp.brake.faults != camp.faults.spec:
                from dataclasses import replace

                camp.brake = replace(camp.brake, faults=camp.faults.spec)  # the record says what acts on it
            obs = camp.begin_landing(self.np_random, scenario)
        except Exception:  # never leave a half-installed brake behind
            (camp.brake, camp.degradation, self.profile_name, self._np_random, self._np_random_seed,
             camp.faults) = saved  # fmt: skip
            self._needs_reset = True
            raise
        self._needs_reset = False
        if self.render_mode is not None:
            self._history = []
            self._frame = None
            if self._renderer is not None:
                self._renderer.reset()
            self._record()
            if self.render_mode == "human":
                self._show()
        self._landing_info = {"scenario": camp.scenario.name, "landing_number": camp.brake.landings + 1}
        info = {
            **self._landing_info,
            "brake_replaced": replaced,
            "tire_replaced": bool(camp.tire_replaced),
            "end_reason": K.STATUS_NAMES[K.RUNNING],
            "cost": 0.0,
        }
        if self.fixed_info:
            info["true_state"] = camp.true_state()
            return self._first_obs(obs), info
        if camp.faults:
            info["faults"] = camp.active_faults()
        if cut is not None:
            info["interrupted_landing"] = cut
        if self.true_state_info:
            info["true_state"] = camp.true_state()
        return self._first_obs(obs), info

    def _first_obs(self, obs: np.ndarray) -> np.ndarray:
        """The observation at touchdown: with ``history`` k, the first sample repeated k times."""
        if self.history == 1:
            return obs.copy()
        self._stack[:] = np.tile(obs, self.history)
        return self._stack.copy()

    def _next_obs(self, obs: np.ndarray) -> np.ndarray:
        """The observation after a step: the last k samples, oldest first."""
        if self.history == 1:
            return obs.copy()
        st = self._stack
        st[: -K.N_OBS] = st[K.N_OBS :]
        st[-K.N_OBS :] = obs
        return st.copy()

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(): the landing has ended")
        a = _action_value(action)
        camp = self.campaign
        reward, status = camp.step(a)
        terminated = status == K.STOPPED or status == K.LOCKED or status == K.END_OF_LIFE
        truncated = status == K.TIME_LIMIT
        info: dict[str, Any] = {
            **self._landing_info,
            "brake_replaced": False,
            "tire_replaced": False,
            "end_reason": K.STATUS_NAMES[status],
            "cost": camp.last_cost,  # (COST.step_cost's operations, in the compiled step)
        }
        if self.true_state_info or self.fixed_info or status != K.RUNNING:
            info["true_state"] = camp.true_state()
        if status != K.RUNNING:
            self._needs_reset = True
            if not self.fixed_info:
                info["landing"] = camp.summary()
                info["brake_state"] = camp.brake.to_dict()
        if self.render_mode is not None:
            self._record()
            if self.render_mode == "human":
                self._show()
        return self._next_obs(camp.obs), reward, terminated, truncated, info

    # ---- rendering -------------------------------------------------------------------
    def _record(self) -> None:
        s = self.campaign.state
        r = self.campaign.params[K.P_RBAR] - s[K.S_Z]
        self._history.append((s[K.S_T], s[K.S_V], s[K.S_W] * r, s[K.S_SLIP], s[K.S_P] / 1e5))

    def render(self) -> np.ndarray | None:
        """The landing so far as an (H, W, 3) uint8 image; a new drawing every ``render_every`` steps
        and at the landing's end, the previous frame in between (a few ms per drawing). In
        ``"human"`` mode the live window shows it (``reset`` and ``step`` do that already) and
        None is returned."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.render_mode == "human":
            self._show()
            return None
        return self._draw()

    def _show(self) -> None:
        """``render_mode="human"``: a new drawing into the live window (none between drawings)."""
        before = self._frame
        frame = self._draw()
        if frame is before:
            return
        if self._window is None:
            from .render import LiveWindow

            self._window = LiveWindow("AircraftBrake")
        self._window.show(frame, self.render_every * self.sim.control_period)

    def _draw(self) -> np.ndarray:
        n = len(self._history)
        if self._frame is not None and not self._needs_reset and n - self._frame_len < self.render_every:
            return self._frame
        if self._renderer is None:
            from .render import LandingRenderer

            self._renderer = LandingRenderer(v_max=1.1 * max(c.touchdown_speed for c in CONFIGS))
        camp = self.campaign
        landing = camp.brake.landings + (0 if self._needs_reset else 1)
        title = f"{camp.scenario.name}  landing {landing}  true RUL {camp.brake.rul:.3f}"
        self._frame = self._renderer.frame(np.asarray(self._history), title)
        self._frame_len = n
        return self._frame

    def close(self) -> None:
        self._history = []
        self._renderer = None
        self._frame = None
        if self._window is not None:
            self._window.close()
            self._window = None

    def __getstate__(self) -> dict[str, Any]:
        # a copy (deepcopy, pickle: a vector env's checkpoint) leaves the drawing objects behind:
        # they are rebuilt on the next render
        state = self.__dict__.copy()
        state["_renderer"] = state["_window"] = state["_frame"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("_window", None)  # (pickled before the human mode)
        self.__dict__.update(state)


def _profile(name: str):
    return profile(name)


def _brake_from_option(value: Any) -> BrakeState:
    from pathlib import Path

    if isinstance(value, BrakeState):
        return value
    if isinstance(value, dict):
        return BrakeState.from_dict(value)
    if isinstance(value, (str, Path)):
        return BrakeState.load(value)
    raise ValueError(
        f"options['brake_state'] must be a BrakeState, its dict or a JSON path, got {type(value).__name__}"
    )


def _seed_value(seed: Any) -> int | None:
    """A reset seed as a Python int (NumPy integers accepted); ``ValueError`` for anything else."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
    return int(seed)


def _flag(name: str, value: Any) -> bool:
    """A constructor's on/off argument: ``True``/``False`` (a NumPy bool too); anything else, such as
    the string ``"no"`` that ``bool()`` would read as on, raises ``ValueError``."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def numeric_action_array(action: Any) -> np.ndarray:
    """``action`` as an array of real numbers (its shape kept): ints, floats or bools, also in an
    object array; ``ValueError`` for anything else (strings, complex numbers, other objects). The
    single env's and the vector env's check: the same input fails the same way in both."""
    try:
        arr = action if type(action) is np.ndarray else np.asarray(action)
    except (TypeError, ValueError):  # (a ragged list)
        raise ValueError(f"action must be real numbers, got {type(action).__name__} {action!r:.60}") from None
    kind = arr.dtype.kind
    if kind in "biuf":
        return arr
    if kind == "O":
        for x in arr.flat:
            if not isinstance(x, numbers.Real):
                raise ValueError(f"action must be real numbers, got {type(x).__name__} {x!r:.60}")
        return arr.astype(np.float64)
    raise ValueError(f"action must be real numbers, got dtype {arr.dtype}")


def _action_value(action) -> float:
    """The action as a float; raises ValueError on NaN/inf, a non-number or a wrong shape."""
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        a = float(action[0])
    else:
        arr = numeric_action_array(action)
        if arr.size != 1 or arr.ndim > 1:
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        a = float(arr.reshape(()))
    if not math.isfinite(a):
        raise ValueError(f"action must be finite, got {a}")
    return a
