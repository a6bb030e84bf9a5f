"""Compiled closed-loop landing with the reference PID: no Python per physics step.

:func:`simulate_landing` flies one landing of a :class:`~brake_env.landing.BrakeCampaign`
with the compiled PID of :mod:`baselines.pid`. It consumes the generator exactly
as the Gym env does, so ``env.reset(seed=s, options={"scenario": X})`` followed
by :class:`baselines.PIDPolicy` actions gives the same trajectory bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

import baselines.pid as _pid_module
from baselines.pid import N_CSTATE, PIDParams, pid_update
from brake_env import kernels as K
from brake_env.landing import BrakeCampaign
from brake_env.numba_cache import drop_stale_cache, kernel_sources
from brake_env.params import Scenario

# run_pid_block inlines kernels.control_step and pid.pid_update: drop its cache when they change
drop_stale_cache(__file__, (*kernel_sources("kernels", "fastexp"), _pid_module.__file__))

# sensor-trace columns (one row per control instant, row 0 = touchdown)
TRACE_COLUMNS = (
    "t",
    "v_meas",
    "omega_meas",
    "p_meas",
    "current",
    "x",
    "v",
    "omega",
    "pressure",
    "torque",
    "mu_b",
    "slip",
)
T_T, T_VM, T_WM, T_PM, T_I, T_X, T_V, T_W, T_P, T_TB, T_MUB, T_SLIP = range(len(TRACE_COLUMNS))
N_TRACE = len(TRACE_COLUMNS)


@nb.njit(cache=True, inline="always")
def _record(trace, k, s, vm, wm, pm):
    trace[k, T_T] = s[K.S_T]
    trace[k, T_VM] = vm
    trace[k, T_WM] = wm
    trace[k, T_PM] = pm
    trace[k, T_I] = s[K.S_CURRENT]
    trace[k, T_X] = s[K.S_X]
    trace[k, T_V] = s[K.S_V]
    trace[k, T_W] = s[K.S_W]
    trace[k, T_P] = s[K.S_P]
    trace[k, T_TB] = s[K.S_TB]
    trace[k, T_MUB] = s[K.S_MUB]
    trace[k, T_SLIP] = s[K.S_SLIP]


@nb.njit(cache=True)
def run_pid_block(s, p, c, g, noise, row0, obs, trace, k0, record, rsum):
    """Run PID control steps using noise rows row0.. until the block ends or the landing does.

    ``rsum`` is the running return, accumulated step by step in the env's order.
    Returns (rows used, status, running return, trace rows written).
    """
    row = row0
    k = k0
    status = K.RUNNING
    while row < noise.shape[0]:
        a = np.float32(pid_update(c, g, obs, g[0]))
        r, status, vm, wm, pm = K.control_step(s, p, np.float64(a), noise[row], obs)
        rsum += r
        row += 1
        if record:
            _record(trace, k, s, vm, wm, pm)
            k += 1
        if status != K.RUNNING:
            break
    return row - row0, status, rsum, k - k0


@dataclass
class LandingResult:
    """Outcome of :func:`simulate_landing`: the landing summary and the sensor trace (``trace``:
    one row per control instant, columns :data:`TRACE_COLUMNS`; stored column by column, Fortran
    order, so that each channel the monitor reads is contiguous; read-only: edit a copy)."""

    summary: dict[str, Any]
    trace: np.ndarray | None
    actuator: np.ndarray | None = None
    """The landing's kernel parameters at :data:`brake_env.kernels.REPLAY_SLOTS`: where they equal
    those of the monitor's actuator replay, the trace's true pressure is that replay, and the HUMS
    pipeline's sensor checks take it instead of running the replay again (the same bits; only
    while ``trace`` is the simulator's read-only array: a writable trace is replayed)."""

    def column(self, name: str) -> np.ndarray:
        if self.trace is None:
            raise ValueError("the landing was simulated with record=False")
        return self.trace[:, TRACE_COLUMNS.index(name)]


def recorded(rows: np.ndarray) -> np.ndarray:
    """A landing's trace as a :class:`LandingResult` holds it: a read-only Fortran-ordered copy."""
    out = np.array(rows, order="F")
    out.setflags(write=False)
    return out


def simulate_landing(
    campaign: BrakeCampaign,
    rng: np.random.Generator,
    scenario: Scenario | None = None,
    pid=None,
    record: bool = True,
) -> LandingResult:
    """Fly the campaign's next landing with the compiled PID.

    Args:
        campaign: the brake and model; its brake state advances by one landing.
        rng: the generator (the env's ``np_random`` plays this role in the env).
        scenario: fixed scenario, or ``None`` to draw one from the pool.
        pid: :class:`baselines.pid.PIDParams` (default gains when ``None``).
        record: also return the sensor trace (columns ``TRACE_COLUMNS``).
    """
    g = (pid or PIDParams(dt=campaign.sim.control_period)).as_array()
    c = np.zeros(N_CSTATE)
    campaign.begin_landing(rng, scenario)
    s, p, obs = campaign.state, campaign.params, campaign.obs
    n_max = int(np.ceil(campaign.sim.max_time / campaign.sim.control_period)) + 2
    trace = np.empty((n_max, N_TRACE)) if record else np.empty((1, N_TRACE))
    k = 0
    if record:
        vm, wm, pm = campaign.last_measurement
        _record(trace, 0, s, vm, wm, pm)
        k = 1
    status = K.RUNNING
    while status == K.RUNNING:
        campaign.refill_noise()
        used, status, campaign.reward_sum, wrote = run_pid_block(
            s, p, c, g, campaign.noise, campaign.row, obs, trace, k, record, campaign.reward_sum
        )
        campaign.row += used
        k += wrote
    campaign.status = status
    campaign.finish_landing()
    return LandingResult(campaign.summary(), recorded(trace[:k]) if record else None, p[K.REPLAY_SLOTS])
