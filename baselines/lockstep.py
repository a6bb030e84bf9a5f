"""Brake lives in lockstep: K lives with the compiled PID flown at once through the lane kernel.

:func:`iter_lives` flies many brake lives (each its own profile, seed and faults), ``lanes`` of
them at a time: every control step of all running landings is one compiled call, the PID
(:func:`baselines.pid.pid_update`) and the BCU of each landing scalar, their physics vectorized
across landings (:func:`brake_env.lanes.advance_block`). Python runs only where a landing ends:
the landing's summary and recorded trace go to the caller, the lane's next landing is drawn
(:meth:`~brake_env.landing.BrakeCampaign.begin_landing`), and a lane whose brake wore out takes
the next life.

Each life is bit for bit :func:`baselines.lifetime.iter_lifetime` of the same arguments (its own
generator, consumed in the same order; the same kernels): ``tests/test_lockstep.py`` compares
them, HUMS records included.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numba as nb
import numpy as np

import baselines.pid as _pid_module
from baselines.fastpath import N_TRACE, LandingResult, _record, recorded
from baselines.pid import N_CSTATE, PIDParams, pid_update
from brake_env import kernels as K
from brake_env.landing import NOISE_BLOCK
from brake_env.lanes import LANE_BLOCK, advance_block_own, advance_resident, fast_block, gather_params, scratch
from brake_env.numba_cache import drop_stale_cache, kernel_sources

# the step inlines the kernels, the lane kernel and the PID: drop its cache when they change
drop_stale_cache(__file__, (*kernel_sources("kernels", "lanes", "fastexp"), _pid_module.__file__))

DEFAULT_LANES = 16
"""Lives flown at once by default. Fewer than a lane block (64) on purpose: every control step of
a recording life writes a trace row to its own stream, and 64 such streams with the lanes' states,
parameters and noise rows overflow the L1 cache (measured in docs/fleet.md and docs/speed.md). The
lives are the same at any number of lanes."""


@dataclass(frozen=True)
class Life:
    """One brake life to fly: the arguments of :func:`baselines.lifetime.iter_lifetime`."""

    profile: str = "nominal"
    seed: int = 0
    faults: Any = None
    gamma_f: float | None = None
    model: Any = None
    sim: Any = None
    max_landings: int | None = None
    """Stop this life after that many landings (None: at the end of the brake's life)."""
    degradation: Any = None
    """A :class:`~brake_env.wear.DegradationProfile` instead of ``profile``'s (``iter_lifetime``'s)."""


@nb.njit(cache=True, error_model="numpy")
def lockstep_pid(S, P, C, G, noise, row, obs, rsum, trace, tk, status, active, record, idx, pcmd, vb, gb, W, events):
    """Control steps of every active lane with its PID until some lane needs Python.

    Per lane i: state ``S[i]``, parameters ``P[i]``, PID state ``C[i]`` and gains ``G[i]``,
    noise block ``noise[i]`` at row ``row[i]``, observation ``obs[i]``, return ``rsum[i]``, trace
    ``trace[i]`` with ``tk[i]`` rows written (``record``). Returns how many lanes it wrote to
    ``events``: those whose landing ended (``status[i]`` != RUNNING) or whose noise block is used up.
    """
    m = 0
    for i in range(S.shape[0]):
        if active[i]:
            idx[m] = i
            m += 1
    if m == 0:
        return 0
    # the lanes stay the same until this call returns: one block keeps its parameters in W, unless
    # a lane has an actuator fault (its valve's bandwidth, a step parameter, changes at the onset)
    resident = m <= LANE_BLOCK
    nsub = int(P[idx[0], K.P_NSUB])
    for j in range(m):
        resident = resident and int(P[idx[j], K.P_NSUB]) == nsub and P[idx[j], K.P_AF_FLAG] == 0.0
    fast = False
    if resident:
        gather_params(P, idx, 0, m, W)
        fast = fast_block(W, m)
    while True:
        for b0 in range(0, m, LANE_BLOCK):
            n = min(LANE_BLOCK, m - b0)
            for j in range(b0, b0 + n):
                i = idx[j]
                a = np.float32(pid_update(C[i], G[i], obs[i], G[i, 0]))
                pcmd[j], vb[j], gb[j], _ = K.control_begin(S[i], P[i], np.float64(a))
            if resident:
                advance_resident(S, idx, 0, m, pcmd, nsub, fast, W)
            else:
                advance_block_own(S, P, idx, b0, n, pcmd, W)
            for j in range(b0, b0 + n):
                i = idx[j]
                r, st, vm, wm, pm = K.control_end(S[i], P[i], noise[i, row[i]], obs[i], vb[j], gb[j],
                                                  int(P[i, K.P_NSUB]))  # fmt: skip
                rsum[i] += r
                row[i] += 1
                status[i] = st
                if record:
                    _record(trace[i], tk[i], S[i], vm, wm, pm)
                    tk[i] += 1
        e = 0
        for j in range(m):
            i = idx[j]
            if status[i] != K.RUNNING or row[i] == noise.shape[1]:
                events[e] = i
                e += 1
        if e:
            return e


def check_count(name: str, value, allow_none: bool = False):
    """``value`` as an int >= 1 (or None if ``allow_none``), else ``ValueError`` naming ``name``."""
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1{' or None' if allow_none else ''}, got {value!r}")
    return int(value)


class _Lane:
    """The life flying in one lane: its campaign (bound to the lane's rows), generator, index."""

    def __init__(self, index: int, life: Life, campaign, rng: np.random.Generator):
        self.index, self.life, self.campaign, self.rng = index, life, campaign, rng


def iter_lives(
    lives: Sequence[Life],
    lanes: int = DEFAULT_LANES,
    record: bool = True,
    pid: PIDParams | None = None,
    max_landings: int | None = None,
) -> Iterator[tuple[int, dict[str, Any] | None, Any]]:
    """Fly ``lives`` with the PID, ``lanes`` at a time; yields ``(life index, summary, result)``
    for every landing as it ends (lives interleaved; each life's landings in order), and
    ``(life index, None, brake)`` once a life ended (its brake worn out, or ``max_landings``
    flown, or the life's own ``max_landings``), ``brake`` its final
    :class:`~brake_env.wear.BrakeState`. ``result`` is the fast path's
    :class:`~baselines.fastpath.LandingResult` (with the sensor trace if ``record``). The landings
    of life j are those of ``iter_lifetime`` with life j's arguments. ``pid``: the gains of every
    life (default :class:`~baselines.pid.PIDParams` at each life's control period)."""
    from baselines.lifetime import MAX_LANDINGS, new_life
    from brake_env.params import SimulationParams

    lanes = check_count("lanes", lanes)
    check_count("max_landings", max_landings, allow_none=True)
    queue = list(enumerate(lives))
    for j, life in queue:  # (every life checked before the first flies: no error after hours of others)
        if not isinstance(life, Life):
            raise TypeError(f"lives[{j}] must be a baselines.lockstep.Life, got {type(life).__name__}")
        # (its profile, faults and their fit to its physics: what its first landing would refuse)
        new_life(life.profile, life.seed, model=life.model, sim=life.sim, gamma_f=life.gamma_f, faults=life.faults,
                 degradation=life.degradation)  # fmt: skip
        check_count(f"lives[{j}].max_landings", life.max_landings, allow_none=True)
    n = min(lanes, len(queue))
    if n == 0:
        return
    queue.reverse()

    def cap_of(life: Life) -> int:
        """Landings after which the life stops (its cap, else :data:`~baselines.lifetime.MAX_LANDINGS`)."""
        return min(int(m) for m in (max_landings, life.max_landings, MAX_LANDINGS) if m is not None)

    S, P = np.zeros((n, K.N_STATE)), np.zeros((n, K.N_PARAMS))
    noise, obs = np.zeros((n, NOISE_BLOCK, 3)), np.zeros((n, K.N_OBS), dtype=np.float32)
    C, row, rsum = np.zeros((n, N_CSTATE)), np.zeros(n, dtype=np.int64), np.zeros(n)
    status, active = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_)
    sims = [life.sim or SimulationParams() for _, life in queue]
    n_max = max(int(np.ceil(sim.max_time / sim.control_period)) + 2 for sim in sims)  # (trace rows)
    trace = np.empty((n, n_max if record else 1, N_TRACE))
    G = np.zeros((n, len(PIDParams().as_array())))
    tk = np.zeros(n, dtype=np.int64)
    scratch_args = (np.zeros(n, dtype=np.int64), np.zeros(n), np.zeros(n), np.zeros(n), scratch()[0])
    events = np.zeros(n, dtype=np.int64)
    slots: list[_Lane | None] = [None] * n

    def start_landing(i: int) -> None:
        lane = slots[i]
        c = lane.campaign
        c.begin_landing(lane.rng, None)
        C[i] = 0.0
        row[i], rsum[i], status[i], tk[i] = c.row, 0.0, K.RUNNING, 0
        if record:
            _record(trace[i], 0, S[i], *c.last_measurement)
            tk[i] = 1
        active[i] = True

    def start_life(i: int) -> bool:
        if not queue:
            slots[i] = None
            active[i] = False
            return False
        j, life = queue.pop()
        campaign, rng = new_life(life.profile, life.seed, model=life.model, sim=life.sim, gamma_f=life.gamma_f,
                                 faults=life.faults, degradation=life.degradation)  # fmt: skip
        campaign.state, campaign.params, campaign.noise, campaign.obs = S[i], P[i], noise[i], obs[i]
        slots[i] = _Lane(j, life, campaign, rng)
        G[i] = (pid or PIDParams(dt=campaign.sim.control_period)).as_array()  # (as simulate_landing)
        return True

    for i in range(n):
        start_life(i)
    ended: list[tuple[int, int]] = []  # (lane, life index) of lives whose end is still to be yielded
    for i in range(n):
        if slots[i].campaign.brake.worn_out:  # (a brake worn out from the start flies no landing)
            ended.append((i, slots[i].index))
        else:
            start_landing(i)
    while True:
        while ended:
            i, j = ended.pop(0)
            yield j, None, slots[i].campaign.brake
            if start_life(i):
                if slots[i].campaign.brake.worn_out:
                    ended.append((i, slots[i].index))
                else:
                    start_landing(i)
        m = lockstep_pid(S, P, C, G, noise, row, obs, rsum, trace, tk, status, active, record, *scratch_args, events)
        if m == 0 and not active.any():
            return
        for i in events[:m].tolist():
            lane = slots[i]
            c = lane.campaign
            st = int(status[i])
            if st == K.RUNNING:  # noise block used up: the next one, from the life's generator
                lane.rng.standard_normal(out=noise[i])  # (BrakeCampaign.refill_noise, in place)
                row[i] = 0
                continue
            c.row, c.status, c.reward_sum = int(row[i]), st, float(rsum[i])
            c.finish_landing()
            summ = c.summary()
            res = LandingResult(summ, recorded(trace[i, : tk[i]]) if record else None, P[i, K.REPLAY_SLOTS])
            active[i] = False
            yield lane.index, summ, res
            cap = cap_of(lane.life)
            if c.brake.worn_out or c.brake.landings >= cap:  # (not worn out at MAX_LANDINGS: as iter_lifetime)
                ended.append((i, lane.index))
            else:
                start_landing(i)


def life_lengths(lives: Sequence[Life], lanes: int = DEFAULT_LANES) -> list[int]:
    """The landings of each life until its brake wore out, flown in lockstep (those of
    :func:`baselines.lifetime.lifetime_length`); ``RuntimeError`` for a brake not worn out after
    :data:`~baselines.lifetime.MAX_LANDINGS` or its life's ``max_landings``."""
    counts = [0] * len(lives)
    for j, summ, brake in iter_lives(lives, lanes, record=False):
        if summ is not None:
            counts[j] += 1
        elif not brake.worn_out:
            raise RuntimeError(f"lives[{j}]: brake not worn out after {counts[j]} landings")
    return counts
