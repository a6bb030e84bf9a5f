"""Batched vector env: K landings stepped by one compiled kernel call.

``gymnasium.make_vec("brake_env/AircraftBrake-v0", num_envs=K, vectorization_mode="vector_entry_point")``
returns an :class:`AircraftBrakeVectorEnv`. Each sub-env is a full
:class:`~brake_env.env.AircraftBrakeEnv` (own scenario, brake wear state,
degradation profile and generator) whose kernel arrays are *rows* of the batch
arrays ``S (K, N_STATE)``, ``P (K, N_PARAMS)``, ``noise (K, NOISE_BLOCK, 3)`` and
``obs (K, 5)``. A control step of all K landings is one call of
:func:`batch_step` (``numba`` ``parallel=True`` from :func:`parallel_min_envs`
sub-envs), which runs the very kernel :func:`brake_env.kernels.control_step` of
the single env on each row; everything that happens only at a landing's ends
(resets, ``pack_params``, wear update, summaries, refilling a used-up noise
block) runs in Python, for the sub-envs concerned only.

Equivalence: sub-env ``i`` after ``reset(seed=s)`` follows exactly (bit for bit:
no reduction crosses sub-envs) the trajectory of a single env after
``reset(seed=s + i)`` and then ``reset()`` after each landing end, with the
same actions, wear carried across autoresets and brakes replaced at end of life.

Autoreset (``metadata["autoreset_mode"]``, constructor argument ``autoreset_mode``):

* ``NEXT_STEP`` (default, Gymnasium's): the step after a terminal one resets
  that sub-env, ignores its action and returns reward 0, not terminated, not
  truncated, and the reset observation;
* ``SAME_STEP``: the terminal step already returns the reset observation;
  the terminal one is in ``info["final_obs"]`` and the terminal info in
  ``info["final_info"]`` (what the SB3 adapter :mod:`train.sb3_vec` uses);
* ``DISABLED``: ended sub-envs must be reset with ``options["reset_mask"]``.

``info`` is Gymnasium's dict of arrays with ``_key`` masks. Only sub-envs with
an event carry keys: on the step that ends a landing ``"end_reason"``,
``"landing"`` (the end-of-landing summary, a dict of arrays), ``"brake_state"``
and ``"true_state"``; at a reset ``"scenario"``, ``"landing_number"`` and
``"brake_replaced"``. With ``true_state_info=True`` every step carries
``"true_state"`` for all sub-envs (vectorized). The single env's
per-step ``"end_reason"`` of ``"running"`` is not repeated for running sub-envs. The safety cost
(:mod:`brake_env.cost`) is the exception: every reset and step carries ``infos["cost"]``, a float
array of every sub-env's cost of the step (the single env's ``info["cost"]`` bit for bit; 0 for a
sub-env reset by a ``NEXT_STEP`` autoreset or parked; under ``SAME_STEP`` the terminal step's,
as the reward) with ``infos["_cost"]`` all True.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Sequence
from typing import Any

import numba as nb
import numpy as np
from gymnasium import logger
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import kernels as K
from .cost import COST_WEIGHTS
from .env import SIM_KEYWORDS, AircraftBrakeEnv, _flag, _seed_value, numeric_action_array
from .landing import NOISE_BLOCK
from .lanes import LANE_BLOCK, advance_block_own, scratch
from .numba_cache import drop_stale_cache, kernel_sources
from .threads import spinning_threads
from .wear import STATE_FORMAT, STATE_VERSION, BrakeState

drop_stale_cache(__file__, kernel_sources("kernels", "landing", "lanes", "fastexp"))


def parallel_min_envs() -> int:
    """Sub-envs from which the batch kernel runs threaded (``prange``); below it the serial kernel.

    1024, or 256 with ``OMP_WAIT_POLICY=ACTIVE`` (read when called: a vector env reads it at
    construction). Also readable as the module attribute ``PARALLEL_MIN_ENVS``.

    Measured with ``brake speed`` on 2 cores. With ``OMP_WAIT_POLICY=PASSIVE`` (what the kit's
    programs set, :mod:`brake_env.threads`) the threads sleep between steps and waking them costs
    about as much as a few hundred sub-envs' work: the threaded kernel is even with the serial one
    at K = 256, 1.0-1.6x faster at K = 1024 and 1.2-1.8x at K = 4096 (run to run, on a machine
    shared with other jobs). With ``OMP_WAIT_POLICY=ACTIVE`` (set before the first parallel kernel;
    for dedicated cores only: spinning threads on a loaded machine cost milliseconds per step) it
    is about 2x from a few hundred sub-envs on.
    """
    return 256 if spinning_threads() else 1024


def __getattr__(name: str):
    # SPINNING_THREADS and PARALLEL_MIN_ENVS read OMP_WAIT_POLICY when asked, not at import
    if name == "SPINNING_THREADS":
        return spinning_threads()
    if name == "PARALLEL_MIN_ENVS":
        return parallel_min_envs()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_TRUE_STATE_KEYS = (
    "position_m",
    "speed_mps",
    "wheel_speed_radps",
    "slip",
    "pressure_Pa",
    "brake_torque_Nm",
    "mu_b",
    "vertical_load_N",
    "gamma",
)


# ---- the batch kernel ----------------------------------------------------------------------
# kernels.control_step is a long chain of dependent floating-point operations (each physics
# sub-step needs the previous one), so one landing at a time leaves most of the core idle. The
# batch kernel takes the active sub-envs in blocks of lanes.LANE_BLOCK: kernels.control_begin on
# each, the block's physics through brake_env.lanes.advance_block (struct of arrays, vectorized
# across the block's landings), kernels.control_end on each. Each landing still sees exactly the
# operations of kernels.control_step, in the same order, so the results are bit for bit those of
# the single env (tests/test_lanes.py, tests/test_vector.py).


@nb.njit(cache=True, error_model="numpy", inline="always")
def _compact_active(active, reward, status, cost, flags, idx):
    """Indices of the active sub-envs into idx (returns how many); inactive ones get reward and
    cost 0, status running (not terminated, not truncated)."""
    m = 0
    for i in range(active.shape[0]):
        if active[i]:
            idx[m] = i
            m += 1
        else:
            reward[i] = 0.0
            status[i] = K.RUNNING
            cost[i] = 0.0
            flags[0, i] = False
            flags[1, i] = False
    return m


@nb.njit(cache=True, error_model="numpy", inline="always")
def _step_block(b0, n, idx, S, P, A, noise, row, obs, reward, status, rsum, meas, cost, flags, cw, pcmd, vb, gb, W):
    """kernels.control_step of the sub-envs idx[b0:b0+n] (one lane block), scratch W; ``meas[i]``
    the BCU's measurements of the step (v_meas, omega_meas, P_meas in SI), ``cost[i]`` its safety
    cost (:func:`brake_env.kernels.cost_of_step` with the weights ``cw``, the single env's),
    ``flags[0, i]``, ``flags[1, i]`` whether it terminated, truncated the landing."""
    for j in range(b0, b0 + n):
        i = idx[j]
        pcmd[j], vb[j], gb[j], _ = K.control_begin(S[i], P[i], A[i])
    advance_block_own(S, P, idx, b0, n, pcmd, W)
    for j in range(b0, b0 + n):
        i = idx[j]
        ov, hs = S[i, K.S_OVERRUN], S[i, K.S_HIGH_SLIP_T]  # (not touched by the physics: before the step)
        r, st, meas[i, 0], meas[i, 1], meas[i, 2] = K.control_end(S[i], P[i], noise[i, row[i]], obs[i], vb[j], gb[j],
                                                                  int(P[i, K.P_NSUB]))  # fmt: skip
        row[i] += 1
        reward[i] = r
        status[i] = st
        rsum[i] += r
        cost[i] = K.cost_of_step(S[i], P[i], cw, st, ov, hs)
        flags[0, i] = st == K.STOPPED or st == K.LOCKED or st == K.END_OF_LIFE
        flags[1, i] = st == K.TIME_LIMIT


@nb.njit(cache=True, error_model="numpy")
def _collect_events(row, status, active, events, n_rows):
    """Sub-envs that need Python this step: landing ended, or noise block used up."""
    m = 0
    for i in range(status.shape[0]):
        if active[i] and (status[i] != K.RUNNING or row[i] == n_rows):
            events[m] = i
            m += 1
    return m


# Two functions, not one compiled twice: numba's on-disk cache is keyed by the function's
# source, not by the ``parallel`` flag, so one body compiled both ways would share a cache entry.
# ``events`` doubles as the list of active sub-envs before it receives the events.
@nb.njit(cache=True, error_model="numpy")
def batch_step_serial(S, P, A, noise, row, obs, reward, status, rsum, active, events, meas, cost, flags, cw, pcmd,
                      vb, gb, W):  # fmt: skip
    m = _compact_active(active, reward, status, cost, flags, events)
    for b0 in range(0, m, LANE_BLOCK):
        _step_block(b0, min(LANE_BLOCK, m - b0), events, S, P, A, noise, row, obs, reward, status, rsum, meas, cost,
                    flags, cw, pcmd, vb, gb, W[0])  # fmt: skip
    return _collect_events(row, status, active, events, noise.shape[1])


@nb.njit(cache=True, error_model="numpy", parallel=True)
def batch_step_parallel(S, P, A, noise, row, obs, reward, status, rsum, active, events, meas, cost, flags, cw, pcmd,
                        vb, gb, W):  # fmt: skip
    m = _compact_active(active, reward, status, cost, flags, events)
    nblocks = (m + LANE_BLOCK - 1) // LANE_BLOCK
    for q in nb.prange(nblocks):
        b0 = q * LANE_BLOCK
        _step_block(b0, min(LANE_BLOCK, m - b0), events, S, P, A, noise, row, obs, reward, status, rsum, meas, cost,
                    flags, cw, pcmd, vb, gb, W[q])  # fmt: skip
    return _collect_events(row, status, active, events, noise.shape[1])


def batch_step(parallel: bool, *args) -> int:
    """One control step of every active sub-env; returns how many entries of ``events`` it wrote.

    Arguments ``(S, P, A, noise, row, obs, reward, status, rsum, active, events, meas, cost, flags, cw, pcmd, vb,
    gb, W)``: ``A`` float64 actions (K,), ``row`` int64 next noise row per sub-env, ``rsum`` running
    returns, ``meas`` (K, 3) the step's measurements (v_meas, omega_meas, P_meas; the single env's
    ``campaign.last_measurement``), ``cost`` (K,) the step's safety costs with the weights ``cw``
    (lock, overrun, high slip per s: :data:`brake_env.cost.COST`), ``flags`` (2, K) bool the
    step's terminated and truncated;
    ``pcmd``, ``vb``, ``gb`` (K,) float64 scratch, ``W`` the lane-block scratch
    (:func:`brake_env.lanes.scratch`, one block per ``LANE_BLOCK`` sub-envs for the parallel kernel).
    """
    return (batch_step_parallel if parallel else batch_step_serial)(*args)


_BRAKE_FIELDS = tuple(f.name for f in dataclasses.fields(BrakeState))


def _brake_dict(b: BrakeState) -> dict[str, Any]:
    """``b.to_dict()`` without ``dataclasses.asdict``'s deep copy (the fields are scalars)."""
    d: dict[str, Any] = {"format": STATE_FORMAT, "version": STATE_VERSION}
    for f in _BRAKE_FIELDS:
        d[f] = getattr(b, f)
    return d


def _per_env(value, n: int, name: str) -> list:
    """A per-sub-env value: a list of length n is taken element-wise, anything else is shared."""
    if isinstance(value, list):
        if len(value) != n:
            raise ValueError(f"{name} given as a list must have num_envs={n} entries, got {len(value)}")
        return list(value)
    return [value] * n


class AircraftBrakeVectorEnv(VectorEnv):
    """K aircraft landings with persistent brake wear, stepped in one compiled call.

    Args:
        num_envs: K.
        scenario, profile: as for :class:`~brake_env.env.AircraftBrakeEnv`, shared by all
            sub-envs, or a ``list`` of ``num_envs`` values (one per sub-env; a tuple is a
            single ``(config, runway)`` scenario).
        sim, model, true_state_info, control_period, substeps, wear_weight, wear_pricing,
            current_rise_rate, lock_penalty_per_speed, lock_min_speed, lock_slip, version, history,
            split: as for the single env (shared by all sub-envs).
        faults: as for the single env (:mod:`brake_env.faults`), shared, or a ``list`` of
            ``num_envs`` specs (one per sub-env; share a list of fault dicts as a ``FaultSet``,
            its ``spec`` string or a tuple). :meth:`reset`'s options follow the same convention.
        autoreset_mode: ``AutoresetMode`` (or its value string), default ``NEXT_STEP``.
        parallel: force the threaded (True) or serial (False) kernel; default: threaded from
            :func:`parallel_min_envs` sub-envs on a multi-core machine.
        brake_age: ``{"low", "high", "every"}``: every sub-env draws the age of its brake as
            :class:`~brake_env.wrappers.RandomBrakeAge` does (its own generator, seeded by its
            reset seed; the reset info carries ``brake_age``), bit for bit the wrapped single env.
        render_mode: ``None`` or ``"rgb_array"``: :meth:`render` returns sub-env 0's frame (the single
            env's ``rgb_array``, ``render_every`` control steps apart); the other sub-envs do not
            render. Under ``SAME_STEP`` autoreset the frame after a landing's last step is already the
            next landing's touchdown.
        render_every: as for the single env (sub-env 0's drawings).
        max_episode_steps: not supported (use ``sim.max_time``); accepted as ``None`` only.
    """

    metadata = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        scenario=None,
        profile: str | Sequence[str] = "nominal",
        sim=None,
        model=None,
        true_state_info: bool = False,
        control_period: float | None = None,
        substeps: int | None = None,
        wear_weight: float | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        parallel: bool | None = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        version: int = 0,
        history: int | None = None,
        split=None,
        faults=None,
        brake_age: dict | None = None,
        render_every: int = 5,
        wear_pricing: str | None = None,
        current_rise_rate: float | None = None,
        lock_penalty_per_speed: float | None = None,
        lock_min_speed: float | None = None,
        lock_slip: float | None = None,
    ):
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(
                f"render_mode must be 'rgb_array' (sub-env 0's frame) or None, got {render_mode!r}; "
                "a live window: a single AircraftBrakeEnv(render_mode='human')"
            )
        if max_episode_steps is not None:
            raise ValueError("max_episode_steps is not supported by the vector env: set SimulationParams.max_time")
        n = int(num_envs)
        self.num_envs = n
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = render_mode
        self.true_state_info = _flag("true_state_info", true_state_info)
        if parallel is None:
            parallel = n >= parallel_min_envs() and nb.config.NUMBA_NUM_THREADS > 1
        self.parallel = _flag("parallel", parallel)

        sim_keywords = {k: v for k, v in locals().items() if k in SIM_KEYWORDS}
        scenarios = _per_env(scenario, n, "scenario")
        profiles = _per_env(profile, n, "profile")
        fault_sets = _per_env(faults, n, "faults")
        # sub-envs: the single env's reset logic, on rows of the batch arrays
        self.envs: list[AircraftBrakeEnv] = [
            AircraftBrakeEnv(
                scenario=scenarios[i],
                profile=profiles[i],
                sim=sim,
                model=model,
                **sim_keywords,
                version=version,
                history=history,
                split=split,
                faults=fault_sets[i],
                render_mode=render_mode if i == 0 else None,
                render_every=render_every,
            )
            for i in range(n)
        ]
        self.metadata["render_fps"] = self.envs[0].metadata["render_fps"]
        self.version = self.envs[0].version
        self.history = self.envs[0].history
        self.brake_age = None if brake_age is None else dict(brake_age)
        self._ages = None
        if brake_age is not None:
            from .wrappers import BrakeAgeDraws

            if not isinstance(brake_age, dict) or set(brake_age) - {"low", "high", "every"}:
                raise ValueError(f"brake_age must be a dict of low, high, every, got {brake_age!r}")
            self._ages = [BrakeAgeDraws(**brake_age) for _ in range(n)]
        # with history k > 1 the observation is the last k BCU samples of every sub-env, oldest first
        self._hist = np.zeros((n, K.N_OBS * self.history), dtype=np.float32) if self.history > 1 else None
        self.S = np.zeros((n, K.N_STATE))
        self.P = np.zeros((n, K.N_PARAMS))
        self.noise = np.zeros((n, NOISE_BLOCK, 3))
        self.obs = np.zeros((n, K.N_OBS), dtype=np.float32)
        self.row = np.zeros(n, dtype=np.int64)
        self.rsum = np.zeros(n)
        self.reward = np.zeros(n)
        self.status = np.zeros(n, dtype=np.int64)
        self.cost = np.zeros(n)
        """Every sub-env's safety cost of the last step (``info["cost"]``, :mod:`brake_env.cost`)."""
        self._flags = np.zeros((2, n), dtype=np.bool_)  # the last step's terminated, truncated (the kernel's)
        self.active = np.ones(n, dtype=np.bool_)
        self._events = np.zeros(n, dtype=np.int64)
        self.measurements = np.zeros((n, 3))
        """The BCU's measurements of each sub-env's last step (v_meas, omega_meas, P_meas in SI; the
        single env's ``campaign.last_measurement``; at a reset, the touchdown sample)."""
        self.ended_landings: dict[int, tuple] = {}
        """The landings the last step ended, by sub-env: (the last BCU sample (t, v_meas, omega_meas,
        P_meas, current), the scenario flown, the brake after it), taken before an autoreset."""
        self._actions = np.zeros(n)
        self._scratch = (np.zeros(n), np.zeros(n), np.zeros(n), scratch(-(-n // LANE_BLOCK)))
        self._bind_rows()
        self.sim = self.envs[0].sim

        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)

        self._pending: list[int] = []  # sub-envs to reset at the next step (NEXT_STEP)
        self._ended: set[int] = set()  # sub-envs whose landing ended and that were not reset (DISABLED)
        self._initialized = np.zeros(n, dtype=np.bool_)
        self._all_initialized = False

    def _bind_rows(self) -> None:
        """Make every sub-env's kernel arrays views of its rows of the batch arrays."""
        for i, e in enumerate(self.envs):
            c = e.campaign
            c.state, c.params, c.noise, c.obs = self.S[i], self.P[i], self.noise[i], self.obs[i]

    def __setstate__(self, state: dict[str, Any]) -> None:
        # pickle and deepcopy restore the sub-envs' arrays as copies: bind them to the batch rows again
        self.__dict__.update(state)
        if "measurements" not in state:  # (pickled before the vector env kept them)
            self.measurements = np.zeros((self.num_envs, 3))
        if "ended_landings" not in state:
            self.ended_landings = {}
        if "cost" not in state:  # (pickled before the cost channel)
            self.cost = np.zeros(self.num_envs)
        if "_flags" not in state:  # (pickled before the kernel wrote the flags: they follow the status)
            st = self.status
            self._flags = np.stack([(st == K.STOPPED) | (st == K.LOCKED) | (st == K.END_OF_LIFE), st == K.TIME_LIMIT])
        if "_ages" not in state:  # (pickled before brake_age)
            self.brake_age, self._ages = None, None
        self._bind_rows()

    # ---- properties ------------------------------------------------------------------
    @property
    def brake_states(self) -> list:
        """The persistent :class:`~brake_env.wear.BrakeState` of every sub-env."""
        return [e.campaign.brake for e in self.envs]

    @property
    def scenarios(self) -> list[str]:
        """Scenario name of every sub-env's current landing."""
        return [e.campaign.scenario.name for e in self.envs]

    # per sub-env, at the current control instant: read-only views of the batch state (no copy),
    # the vector counterparts of BrakeCampaign.time, .current and .brake_torque
    def _column(self, slot: int) -> np.ndarray:
        col = self.S[:, slot]
        col.flags.writeable = False
        return col

    @property
    def times(self) -> np.ndarray:
        """Time since touchdown of every sub-env, s (num_envs,), a read-only view."""
        return self._column(K.S_T)

    @property
    def currents(self) -> np.ndarray:
        """Servo-valve current each sub-env applied in its last step, A (num_envs,), a read-only view."""
        return self._column(K.S_CURRENT)

    @property
    def brake_torques(self) -> np.ndarray:
        """True brake torque of every sub-env after its last step, N m (num_envs,), a read-only view."""
        return self._column(K.S_TB)

    # ---- reset -----------------------------------------------------------------------
    def _reset_sub(self, i: int, seed: int | None, options: dict | None) -> dict[str, Any]:
        """Reset sub-env i exactly as the single env does; returns its reset info (renamed keys)."""
        env = self.envs[i]
        if not env._needs_reset:  # still running: the single env cuts it short with the right totals
            camp = env.campaign
            camp.row = int(self.row[i])
            camp.reward_sum = float(self.rsum[i])
        age = None
        if self._ages is not None:
            options, age = self._ages[i].options(seed, options)
        _, info = env.reset(seed=seed, options=options)
        if self._ages is not None:
            info = {**info, "brake_age": age}
        self.row[i] = env.campaign.row
        self.measurements[i] = env.campaign.last_measurement
        self.rsum[i] = 0.0
        self._ended.discard(i)
        info.pop("end_reason", None)  # (the vector env's infos carry events only: no "running")
        info.pop("cost", None)  # (an array of every sub-env: reset and step)
        if self.true_state_info:
            info.pop("true_state", None)
        return info

    def _sub_options(self, options: dict[str, Any]) -> list[dict[str, Any] | None]:
        """Each sub-env's reset options: a ``list`` value holds one entry per sub-env (the constructor's
        convention), anything else (a tuple scenario, a ``FaultSet`` or spec string) is shared."""
        n = self.num_envs
        per = {k: _per_env(v, n, f"options[{k!r}]") for k, v in options.items()}
        return [{k: v[i] for k, v in per.items()} or None for i in range(n)]

    def _check_reset(self, i: int, seed: int | None, options: dict[str, Any] | None) -> None:
        """Raise what resetting sub-env ``i`` with ``seed`` and ``options`` would raise, changing nothing
        (the single env's reset on a copy of the sub-env)."""
        probe = copy.deepcopy(self.envs[i])  # (its kernel arrays become copies of the batch rows)
        if not probe._needs_reset:
            probe.campaign.row, probe.campaign.reward_sum = int(self.row[i]), float(self.rsum[i])
        probe.reset(seed=seed, options=options)

    def reset_core(self, seed=None, options: dict[str, Any] | None = None) -> tuple[list[int], list[dict]]:
        """Reset the sub-envs (see :meth:`reset`); returns the reset sub-envs and their infos."""
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            idx = list(range(n))
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},)")
            idx = np.flatnonzero(mask).tolist()
        if seed is None or isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            seeds = [None] * n if seed is None else [int(seed) + i for i in range(n)]
        else:
            if isinstance(seed, (str, bytes, bool, np.bool_)) or not hasattr(seed, "__len__"):
                raise ValueError(f"seed must be None, an integer or a list of num_envs={n} seeds, got {seed!r}")
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"a list of seeds must have num_envs={n} entries, got {len(seeds)}")
        # validate every seed before any sub-env is reset: a bad one must not leave half of them reset
        seeds = [_seed_value(s) for s in seeds]
        opts = self._sub_options(options)
        if options:  # and every reset sub-env's options (a dry run on a copy: the single env's own checks)
            for i in idx:
                self._check_reset(i, seeds[i], opts[i])
        infos = [self._reset_sub(i, seeds[i], opts[i]) for i in idx]
        self.active[idx] = True  # (a parked sub-env steps again)
        self._fill_history(idx)
        if mask is None:
            self._pending = []
            self._initialized[:] = True
        else:
            self._pending = [i for i in self._pending if not mask[i]]
            self._initialized |= mask
        self._all_initialized = bool(self._initialized.all())
        return idx, infos

    def park(self, i: int) -> None:
        """Stop stepping sub-env ``i`` (its landing ended, or is abandoned) until it is reset with
        ``options["reset_mask"]``: a caller done with one sub-env keeps stepping the others."""
        if not 0 <= i < self.num_envs:
            raise ValueError(f"sub-env {i} out of range(0, {self.num_envs})")
        self.active[i] = False
        self._ended.discard(i)
        self._pending = [x for x in self._pending if x != i]

    def reset(
        self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset all sub-envs (or those of ``options["reset_mask"]``).

        ``seed``: ``None`` continues every campaign with its worn brake (a sub-env never
        seeded gets an OS-entropy generator), an ``int`` s seeds sub-env i with s + i (a
        new brake campaign each, as the single env's ``reset(seed=s + i)``), or a list of
        per-sub-env seeds. Other ``options`` keys go to the reset sub-envs' single-env ``reset``
        (``scenario``, ``profile``, ``brake_state``, ``wear_fraction``, ``faults``) with the
        constructor's convention: a ``list`` holds one value per sub-env (``num_envs`` entries,
        indexed by sub-env also with a ``reset_mask``), anything else is shared by all (a
        ``(config, runway)`` tuple is one scenario; share several faults as a ``FaultSet``, its
        ``spec`` string or a tuple). Every seed and every reset sub-env's options are checked
        before any sub-env is reset: a ``ValueError`` leaves all of them as they were.
        """
        idx, reset_infos = self.reset_core(seed, options)
        infos = self._add_infos({}, idx, reset_infos)
        self.cost[:] = 0.0
        infos["cost"], infos["_cost"] = self.cost.copy(), np.ones(self.num_envs, np.bool_)
        if self.true_state_info:
            infos["true_state"], infos["_true_state"] = self._true_state_arrays(), np.ones(self.num_envs, np.bool_)
        return self.observations(), infos

    # ---- observations ----------------------------------------------------------------
    def observations(self) -> np.ndarray:
        """A copy of the batch observation, (num_envs, 5 history)."""
        return self.obs.copy() if self._hist is None else self._hist.copy()

    def _fill_history(self, idx) -> None:
        """Sub-envs just reset: their history is the touchdown sample repeated (as the single env)."""
        if self._hist is not None:
            for i in idx:
                self._hist[i] = np.tile(self.obs[i], self.history)

    def _push_history(self) -> None:
        """After a step: every sub-env's history moves on by the new sample."""
        h = self._hist
        if h is not None:
            h[:, : -K.N_OBS] = h[:, K.N_OBS :]
            h[:, -K.N_OBS :] = self.obs

    # ---- step ------------------------------------------------------------------------
    def _actions_array(self, actions) -> np.ndarray:
        a = numeric_action_array(actions)  # (the single env's check and message)
        n = self.num_envs
        if a.shape not in ((n, 1), (n,)):
            raise ValueError(f"actions must have shape ({n}, 1) or ({n},), got {a.shape}")
        np.copyto(self._actions, a.reshape(n), casting="unsafe")
        return self._actions

    def step_core(self, actions) -> tuple[list[int], list[dict], list[int], list[dict], list[np.ndarray]]:
        """Advance every sub-env one control step; the batched arrays plus the per-event details.

        Returns ``(ended, end_infos, resets, reset_infos, final_obs)``: the sub-envs whose
        landing ended this step with their single-env step info, the sub-envs reset
        this step with their reset info, and (SAME_STEP) the terminal observations
        of the ended sub-envs. ``self.obs``, ``self.reward`` and ``self.status`` hold the
        batch results. The Gymnasium ``step`` and the SB3 adapter build on it.
        """
        if not self._all_initialized:
            raise RuntimeError("call reset() on every sub-env before step()")
        if self._ended:
            raise RuntimeError(f"sub-envs {sorted(self._ended)} ended: reset them (options['reset_mask']) first")
        a = self._actions_array(actions)
        pending = self._pending
        if not np.isfinite(a).all():
            bad = ~np.isfinite(a)
            bad[pending] = False
            if bad.any():
                raise ValueError(f"actions must be finite; sub-envs {np.flatnonzero(bad).tolist()} got {a[bad]}")
        resets, reset_infos = pending, []
        if pending:
            for i in pending:
                reset_infos.append(self._reset_sub(i, None, None))
            self.active[pending] = False
            self._pending = []
        m = batch_step(
            self.parallel,
            self.S,
            self.P,
            a,
            self.noise,
            self.row,
            self.obs,
            self.reward,
            self.status,
            self.rsum,
            self.active,
            self._events,
            self.measurements,
            self.cost,  # (the single env's step cost, brake_env.cost, element by element; not stepped: 0)
            self._flags,
            COST_WEIGHTS,
            *self._scratch,
        )
        if self.render_mode is not None and self.active[0]:
            self.envs[0]._record()  # (before an autoreset of this step clears its drawing)
        if resets:
            self.active[resets] = True
        if self._hist is not None:
            self._push_history()
            self._fill_history(resets)
        ended, end_infos, final_obs = [], [], []
        self.ended_landings = {}
        for i in self._events[:m].tolist():
            st = int(self.status[i])
            env = self.envs[i]
            camp = env.campaign
            if st == K.RUNNING:  # noise block used up: draw the next one now (same generator order)
                camp.rng.standard_normal(out=camp.noise)
                self.row[i] = 0
                continue
            camp.row = int(self.row[i])
            camp.status = st
            camp.reward_sum = float(self.rsum[i])
            last = (float(self.S[i, K.S_T]), *self.measurements[i].tolist(), float(self.S[i, K.S_CURRENT]))
            camp.finish_landing()
            self.ended_landings[i] = (last, camp.scenario, camp.brake)
            env._needs_reset = True
            info: dict[str, Any] = {"end_reason": K.STATUS_NAMES[st]}
            if not self.true_state_info:
                info["true_state"] = camp.true_state()
            info["landing"] = camp.summary()
            info["brake_state"] = _brake_dict(camp.brake)
            ended.append(i)
            end_infos.append(info)
        if ended:
            mode = self.autoreset_mode
            if mode is AutoresetMode.NEXT_STEP:
                self._pending = ended
            elif mode is AutoresetMode.SAME_STEP:
                for i in ended:
                    final_obs.append(self.obs[i].copy() if self._hist is None else self._hist[i].copy())
                    reset_infos.append(self._reset_sub(i, None, None))
                self._fill_history(ended)
                resets = resets + ended
            else:
                self._ended.update(ended)
        return ended, end_infos, resets, reset_infos, final_obs

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        ended, end_infos, resets, reset_infos, final_obs = self.step_core(actions)
        terminated, truncated = self._flags[0].copy(), self._flags[1].copy()
        infos: dict[str, Any] = {}
        if ended:
            if self.autoreset_mode is AutoresetMode.SAME_STEP:
                finals = [{"final_obs": fo, "final_info": inf} for fo, inf in zip(final_obs, end_infos, strict=True)]
                infos = self._add_infos(infos, ended, finals)
            else:
                infos = self._add_infos(infos, ended, end_infos)
        if resets:
            infos = self._add_infos(infos, resets, reset_infos)
        infos["cost"], infos["_cost"] = self.cost.copy(), np.ones(self.num_envs, np.bool_)
        if self.true_state_info:
            infos["true_state"], infos["_true_state"] = self._true_state_arrays(), np.ones(self.num_envs, np.bool_)
        return self.observations(), self.reward.copy(), terminated, truncated, infos

    def _add_infos(self, infos: dict[str, Any], idx: Sequence[int], dicts: Sequence[dict]) -> dict[str, Any]:
        """``VectorEnv._add_info`` for many sub-envs at once: the same dict of arrays and ``_key`` masks."""
        n = self.num_envs
        keys: dict[str, None] = {}
        for d in dicts:
            keys.update(dict.fromkeys(d))
        for key in keys:
            ii = [i for i, d in zip(idx, dicts, strict=True) if key in d]
            vals = [d[key] for d in dicts if key in d]
            v0 = vals[0]
            if key == "final_obs" or not isinstance(v0, dict):
                arr = infos.get(key)
                if arr is None:
                    if key != "final_obs" and (type(v0) in (int, float, bool) or issubclass(type(v0), np.number)):
                        arr = np.zeros(n, dtype=type(v0))
                    elif key != "final_obs" and isinstance(v0, np.ndarray):
                        arr = np.zeros((n, *v0.shape), dtype=v0.dtype)
                    else:
                        arr = np.full(n, None, dtype=object)
                if arr.dtype == object:
                    for i, v in zip(ii, vals, strict=True):
                        arr[i] = v
                else:
                    arr[ii] = vals
            else:
                arr = self._add_infos(infos.get(key, {}), ii, vals)
            mask = infos.get(f"_{key}")
            if mask is None:
                mask = np.zeros(n, dtype=np.bool_)
            mask[ii] = True
            infos[key], infos[f"_{key}"] = arr, mask
        return infos

    def _true_state_arrays(self) -> dict[str, np.ndarray]:
        S, P = self.S, self.P
        cols = (K.S_X, K.S_V, K.S_W, K.S_SLIP, K.S_P, K.S_TB, K.S_MUB, K.S_FZ)
        out = {k: S[:, c].copy() for k, c in zip(_TRUE_STATE_KEYS[:-1], cols, strict=True)}
        out["gamma"] = P[:, K.P_GAMMA0] + S[:, K.S_GAMMA]
        return out

    def render(self) -> np.ndarray | None:
        """Sub-env 0's landing so far as an (H, W, 3) uint8 image (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        return self.envs[0].render()

    def close_extras(self, **kwargs) -> None:
        for e in self.envs:
            e.close()


def make_vector_env(num_envs: int = 1, **kwargs) -> AircraftBrakeVectorEnv:
    """The ``vector_entry_point`` of ``brake_env/AircraftBrake-v0``."""
    return AircraftBrakeVectorEnv(num_envs=num_envs, **kwargs)


__all__ = ["AircraftBrakeVectorEnv", "batch_step", "make_vector_env", "parallel_min_envs"]
