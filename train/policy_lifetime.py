"""Run-to-failure with any controller: the brake life a policy gives, with the HUMS pipeline.

``brake life one --policy MODEL.zip`` (or ``zero``, ``full``, ``random``, ``pid-env``)
lands one brake from new to end of life through the Gymnasium env under
:class:`monitor.HUMSWrapper`, with the policy choosing every action, and writes
the same record as the PID run (RUL true/estimated, Z, flags, mu_b, c_e per
landing) plus what the controller did on each landing (stopping distance, end
reason). It answers the question the kit is for: what does this controller
do to the brake's life and to its health alarms?
"""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

DEFAULT_POLICY_LANES = 64
"""Lives a batched policy flies at once by default (:func:`run_policy_lives`)."""
MIN_ROWS = DEFAULT_POLICY_LANES
"""Rows of every batched prediction of :func:`run_policy_lives` at least (idle lanes repeat an
observation): ``max(lanes, MIN_ROWS)`` rows at every step of a run. PyTorch's CPU matrix products
give a row the same result whatever the **contents** of the other rows (:func:`rows_independent`
checks it), but not whatever their **number**: a network's action for one observation differs in
the last bit between 1 and 96 rows at 52 of those 96 batch sizes (``models/ppo_direct.zip``,
measured). One row count for every run up to 64 lanes keeps the lives independent of the lanes
and of the number of lives a run or a Monte Carlo chunk holds."""
RUNNING, NEW_LANDING, ENDED = 0, 1, 2


def run_policy_lifetime(
    policy: str,
    profile: str,
    seed: int,
    action_mode: str | None = None,
    algo: str | None = None,
    max_landings: int = 1000,
    progress: bool = False,
    detector_params=None,
    vecnormalize=None,
    env: str | None = None,
    faults=None,
) -> dict[str, Any]:
    """One brake life under ``policy`` (see :func:`train.policies.load_policy`: a model runs in the
    mode and normalization of its metadata; ``pid-env`` = the PID through the env); stops at end of
    life or after ``max_landings`` (``life_landings`` is then None). The life of
    :func:`run_policy_lives` with one lane.
    """
    (_, r), = run_policy_lives(
        policy, [(profile, seed, faults)], 1, action_mode, algo, max_landings, detector_params, vecnormalize, env,
        progress="landings" if progress else None, pad=False,
    )  # fmt: skip
    return r


def run_policy_lives(
    policy: str,
    lives: list[tuple],
    lanes: int = DEFAULT_POLICY_LANES,
    action_mode: str | None = None,
    algo: str | None = None,
    max_landings: int = 1000,
    detector_params=None,
    vecnormalize=None,
    env: str | None = None,
    progress: str | None = None,
    pad: bool = True,
) -> Iterator[tuple[int, dict[str, Any]]]:
    """Brake lives ``(profile, seed[, faults])`` under ``policy``, ``lanes`` of them at once;
    yields ``(index, record)`` as each life ends (the record of :func:`run_policy_lifetime`).

    Every lane is its own env (the policy's, under :class:`monitor.HUMSWrapper`), reset with the
    life's seed; the lanes step in lockstep. An SB3 model acts for all of them in one batched
    prediction per control step (a recurrent one keeps one LSTM state per lane); a built-in policy
    (one per life: the PID keeps its own state) acts lane by lane. A direct-mode model without env
    options (a history aside) flies its lanes as the sub-envs of one compiled vector env instead
    (:func:`_vector_lives`): the same lives, without Python per lane and step.

    A built-in policy's lives are bit for bit :func:`run_policy_lifetime`'s whatever ``lanes``.
    An SB3 model predicts in batches of ``max(lanes, MIN_ROWS)`` rows at every step (``pad``),
    where each row's action depends on that row alone: every life is then the same whatever the
    other lives, their number, the workers that fly them and ``lanes`` up to :data:`MIN_ROWS`
    (checked on the model first, :func:`rows_independent`; a ``RuntimeWarning`` says so if not);
    with more lanes, the same for the same ``lanes``. It is not :func:`run_policy_lifetime`'s life of the same
    seed: PyTorch rounds a one-row prediction differently (by about 1e-7 of the action), and once
    that changes a landing's length by a noise block the life draws other landings: the same
    distribution of lives, not the same lives. ``pad=False``: batches of ``lanes`` rows (with one
    lane, :func:`run_policy_lifetime` itself). ``progress``: ``"landings"`` or ``"lives"`` (a tqdm
    bar on stderr), or None.
    """
    from baselines.lockstep import check_count
    from brake_env.faults import parse_faults

    from .lifetime_record import PROFILES
    from .policies import BUILTIN_POLICIES, load_policy

    lanes = check_count("lanes", lanes)
    max_landings = check_count("max_landings", max_landings)
    specs = []
    for x in lives:
        if not isinstance(x, (tuple, list)) or len(x) not in (2, 3) or x[0] not in PROFILES:
            raise ValueError(f"a life is (profile, seed[, faults]) with profile in {PROFILES}, got {x!r}")
        specs.append((x[0], x[1], parse_faults(x[2] if len(x) == 3 else None)))
    builtin = policy == "pid-env" or policy in BUILTIN_POLICIES
    # the paper's run-to-failure: landings drawn from its 32 scenarios; built-in policies fly v0
    # (so "pid-env" is the compiled PID lifetime bit for bit); a model, a policy file or a callable
    # flies the env it declares (a model: the one it was trained on; see load_policy)
    env_version = env or ("v0" if builtin else None)

    def load(seed: int):
        return load_policy("pid" if policy == "pid-env" else policy, algo, seed, action_mode, vecnormalize, env_version)

    shared = None if builtin else load(0)  # (a model is the same for every life)
    if shared is not None and shared.act_batch is None:  # a policy with a reset() hook: one per life
        shared = None
    batched = shared is not None and shared.act_batch is not None
    queue = list(enumerate(specs))[::-1]
    n = min(lanes, len(queue))
    slots: list[_PolicyLife | None] = [None] * n
    bar = None
    if progress is not None:
        from tqdm import tqdm

        total = max_landings if progress == "landings" and len(specs) == 1 else len(specs)
        unit = "landing" if progress == "landings" and len(specs) == 1 else "life"
        desc = f"{policy} {specs[0][0]} seed {specs[0][1]}" if len(specs) == 1 else f"{policy}: {len(specs)} lives"
        bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr)

    def start(i: int) -> None:
        slots[i] = None
        if queue:
            j, (profile, seed, fs) = queue.pop()
            pol = shared or load(seed)
            slots[i] = _PolicyLife(j, pol, profile, seed, fs, detector_params, max_landings, policy)

    if n == 0:
        return
    try:
        if batched and pad and _vector_ready(shared):  # the compiled vector env: no Python per lane and step
            yield from _vector_lives(shared, queue, n, max_landings, detector_params, policy, bar, max(lanes, MIN_ROWS))
            return
        for i in range(n):
            start(i)
        rows = max(lanes, MIN_ROWS) if pad else n  # (the requested lanes, not the lives: one row count)
        obs = np.stack([s.obs for s in slots] + [slots[0].obs] * (rows - n))
        if batched and pad:
            _check_rows(shared, obs, policy)
        first = np.ones(rows, dtype=bool)  # the lanes whose landing starts at this step
        while any(s is not None for s in slots):
            act = shared.act_batch(obs, first) if batched else None  # (an idle lane: its last observation)
            first[:] = False
            for i, life in enumerate(slots):
                if life is None:
                    continue
                st = life.step(act[i] if batched else life.pol(life.obs))
                if st == RUNNING:
                    obs[i] = life.obs
                    continue
                if bar is not None and unit == "landing":
                    bar.update(1)
                if st == ENDED:
                    yield life.index, life.finish()
                    if bar is not None and unit == "life":
                        bar.update(1)
                    start(i)
                    life = slots[i]
                if life is not None:
                    obs[i] = life.obs
                first[i] = True
    finally:
        if bar is not None:
            bar.close()


def _vector_ready(pol) -> bool:
    """Whether ``pol``'s env is the plain env in the direct mode (a history and plant options at most):
    then its lanes can be the sub-envs of the compiled vector env, bit for bit the single envs."""
    from .envs import PLANT_OPTIONS

    return pol.action_mode == "direct" and set(pol.env_kwargs) <= {"history", *PLANT_OPTIONS}


def _vector_lives(pol, queue: list, n: int, max_landings: int, detector_params, name: str, bar, rows: int):
    """:func:`run_policy_lives`'s lanes as the ``n`` sub-envs of one
    :class:`~brake_env.vector.AircraftBrakeVectorEnv` (``DISABLED`` autoreset: each landing end
    handled here). Each lane records its landing's BCU trace from the batch arrays and runs its
    life's HUMS pipeline at the landing's end, as :class:`monitor.HUMSWrapper` does on the single
    env; a lane whose life ended takes the next (a reset with the life's seed, profile and faults)
    or, with none left, stops stepping. The same lives as the single envs."""
    from gymnasium.vector import AutoresetMode

    from brake_env.vector import AircraftBrakeVectorEnv
    from monitor import HUMSPipeline
    from monitor.pipeline import SensorTrace

    first_lives = [queue.pop() for _ in range(n)]
    venv = AircraftBrakeVectorEnv(
        n, profile=[sp[0] for _, sp in first_lives], faults=[sp[2] for _, sp in first_lives], split="paper32",
        version=int(pol.env[1:]), autoreset_mode=AutoresetMode.DISABLED, **pol.env_kwargs,
    )  # fmt: skip
    venv.reset(seed=[sp[1] for _, sp in first_lives])
    n_max = int(np.ceil(venv.sim.max_time / venv.sim.control_period)) + 2
    buf = np.empty((n, n_max, 6))  # per lane: t, v_meas, omega_meas, P_meas, current, true torque
    k = np.zeros(n, dtype=np.int64)
    lanes: list[_LifeRecord | None] = [None] * n
    T, M, I, TB = venv.times, venv.measurements, venv.currents, venv.brake_torques  # (views)

    def touchdown(i: int) -> None:
        buf[i, 0] = (T[i], *M[i], I[i], TB[i])
        k[i] = 1

    def new_pipe() -> HUMSPipeline:
        return HUMSPipeline(detector_params=detector_params)

    for i, (j, (profile, seed, fs)) in enumerate(first_lives):
        lanes[i] = _LifeRecord(j, profile, seed, fs, new_pipe(), venv.envs[i].campaign, max_landings)
        touchdown(i)
    obs = np.concatenate([venv.observations(), np.repeat(venv.observations()[:1], rows - n, 0)])
    _check_rows(pol, obs, name)
    first = np.ones(rows, dtype=bool)
    idle = np.zeros(rows, dtype=bool)
    none = [None] * n
    while any(x is not None for x in lanes):
        obs[:n] = venv.observations()
        act = np.asarray(pol.act_batch(obs, first))
        first[:] = False
        act[idle] = 0.0  # (a lane with no life left: its sub-env no longer steps)
        ended, infos, _, _, _ = venv.step_core(act[:n])
        live = np.flatnonzero(venv.active)
        buf[live, k[live]] = np.column_stack((T[live], M[live], I[live], TB[live]))
        k[live] += 1
        for i, info in zip(ended, infos, strict=True):
            life = lanes[i]
            tr = buf[i, : k[i]]
            trace = SensorTrace(tr[:, 0], tr[:, 1], tr[:, 2], tr[:, 3], current=tr[:, 4])
            rep = life.pipe.process(trace, life.camp.scenario.config, simulated=True).to_dict()
            over = life.add_landing(info["landing"], rep, tr[:, 5], tr[:, 3])
            if bar is not None and bar.unit == "landing":
                bar.update(1)
            mask = np.zeros(n, dtype=bool)
            mask[i] = True
            if not over:
                venv.reset_core(None, {"reset_mask": mask})  # the next landing of this brake
            else:
                yield life.index, life.record(pol, name)
                if bar is not None and bar.unit == "life":
                    bar.update(1)
                lanes[i] = None
                if queue:
                    j, (profile, seed, fs) = queue.pop()
                    seeds = list(none)
                    seeds[i] = seed
                    venv.reset_core(seeds, {"reset_mask": mask, "profile": profile, "faults": fs.spec})
                    lanes[i] = _LifeRecord(j, profile, seed, fs, new_pipe(), venv.envs[i].campaign, max_landings)
                else:
                    venv.park(i)
                    idle[i] = True
                    continue
            touchdown(i)
            first[i] = True
    venv.close()


class _LifeRecord:
    """The record of one life under a policy, landing by landing: its campaign (``camp``), monitor
    (``pipe``), per-landing lists and whether the brake wore out (:func:`run_policy_lives`)."""

    def __init__(self, index: int, profile: str, seed: int, faults, pipe, camp, max_landings: int):
        from .lifetime_record import new_record

        self.index, self.profile, self.seed, self.faults, self.pipe = index, profile, seed, faults, pipe
        self.camp, self.max_landings = camp, max_landings
        self.kb = camp.model.brake.torque_gain
        self.rec = new_record()
        self.rec.update(stopping_distance_m=[], end_reason=[])
        self.worn = False
        self.t0 = time.perf_counter()

    def add_landing(self, summary: dict, report: dict, torque, p_meas) -> bool:
        """A landing ended: its summary, HUMS report and bench signals (true torque, P_meas per
        sample). Returns whether the life is over (the brake worn out, or ``max_landings`` flown)."""
        from monitor.observer import bench_mu_b_mean

        from .lifetime_record import append_landing

        mu_true = bench_mu_b_mean(np.asarray(torque), np.asarray(p_meas), self.kb, self.pipe.observer.params)
        append_landing(self.rec, summary, report, mu_true)
        self.rec["stopping_distance_m"].append(summary["stopping_distance_m"])
        self.rec["end_reason"].append(summary["end_reason"])
        self.worn = self.camp.brake.worn_out
        return self.worn or len(self.rec["flag"]) >= self.max_landings

    def record(self, pol, name: str) -> dict[str, Any]:
        """The life's record (:func:`run_policy_lifetime`'s)."""
        from .lifetime_record import fault_onset, finish_record

        rec, fs = self.rec, self.faults
        n = len(rec["flag"])
        out: dict[str, Any] = {"policy": name, "action_mode": pol.action_mode}
        out.update(finish_record(rec, self.profile, self.seed, fault_onset(self.profile, fs), self.pipe.detector,
                                 self.t0))  # fmt: skip
        out["faults"], out["fault_names"] = fs.spec, fs.names()
        out["worn_out"] = self.worn
        reasons = rec["end_reason"]
        out["landings_stopped"] = sum(r == "stopped" for r in reasons)
        out["landings_locked"] = sum(r == "locked" for r in reasons)
        out["landings_time_limit"] = sum(r == "time_limit" for r in reasons)
        # over the stopped landings only: a locked or time-limited landing has no stopping distance
        stopped = [d for d, r in zip(rec["stopping_distance_m"], reasons, strict=True) if r == "stopped"]
        out["mean_stopping_distance_m"] = float(np.mean(stopped)) if stopped else None
        if not self.worn:
            out["life_landings"] = None
            out["landings_flown"] = n
        return out


def _check_rows(pol, obs: np.ndarray, name: str) -> None:
    """A ``RuntimeWarning`` if ``pol``'s batched predictions are not :func:`rows_independent`."""
    if not rows_independent(pol, obs):
        import warnings

        warnings.warn(
            f"{name}: this PyTorch build's batched predictions depend on the other rows; the lives flown now "
            "depend on which lives share a batch",
            RuntimeWarning,
            stacklevel=3,
        )


def rows_independent(pol, obs: np.ndarray) -> bool:
    """Whether ``pol``'s batched prediction (``act_batch``) gives a row the same action whatever the
    contents of the other rows, at ``obs``'s number of rows (at least 4): checked on ``obs`` (its
    first row with the others, reversed, and among copies of another row), at the start of a
    landing. (The number of rows may change the last bit: :data:`MIN_ROWS`.)"""
    obs = np.asarray(obs, np.float32)
    if obs.shape[0] < 4:
        obs = np.concatenate([obs] + [obs[:1]] * (4 - obs.shape[0]))
    tries = (
        obs,
        np.concatenate([obs[:1], obs[:0:-1]]),
        np.concatenate([obs[:1], np.repeat(obs[-1:], obs.shape[0] - 1, 0)]),
    )
    acts = [np.asarray(pol.act_batch(o, np.ones(o.shape[0], bool)))[0] for o in tries]
    return all(np.array_equal(a, acts[0]) for a in acts[1:])


class _PolicyLife(_LifeRecord):
    """One brake life flying under a policy in its own env (with the HUMS) (:func:`run_policy_lives`)."""

    def __init__(self, index: int, pol, profile: str, seed: int, faults, detector_params, max_landings: int,
                 name: str):  # fmt: skip
        from monitor import HUMSPipeline
        from monitor.wrappers import HUMSWrapper

        pipe = HUMSPipeline(detector_params=detector_params)
        self.env = HUMSWrapper(pol.make_env(profile=profile, split="paper32", faults=faults), pipeline=pipe)
        super().__init__(index, profile, seed, faults, pipe, self.env.unwrapped.campaign, max_landings)
        self.pol, self.name = pol, name
        self.obs, _ = self.env.reset(seed=seed)
        self._begin()

    def _begin(self) -> None:
        """A landing starts: the policy's state cleared, the bench signals from touchdown."""
        self.pol.reset()
        self.torque, self.p_meas = [self.camp.brake_torque], [self.camp.last_measurement[2]]

    def step(self, action) -> int:
        """One control step: RUNNING, NEW_LANDING (the landing ended; the next one began) or ENDED."""
        camp = self.camp
        self.obs, _, te, tr, info = self.env.step(action)
        self.torque.append(camp.brake_torque)
        self.p_meas.append(camp.last_measurement[2])
        if not (te or tr):
            return RUNNING
        if self.add_landing(info["landing"], info["hums"], self.torque, self.p_meas):
            return ENDED
        self.obs, _ = self.env.reset()
        self._begin()
        return NEW_LANDING

    def finish(self) -> dict[str, Any]:
        """The life's record (its env closed)."""
        self.env.close()
        return self.record(self.pol, self.name)
