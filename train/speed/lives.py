"""``brake speed``'s brake-life rows: the compiled fast paths, lives in lockstep with and without
the HUMS, the physics sub-steps, a policy's lives, the Ray backend."""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from .base import STEP_ACTION, Figure, _best_time, _best_times


# ---- 4. fast paths -------------------------------------------------------------------------
def bench_fastpath(quick: bool) -> list[Figure]:
    import gymnasium as gym

    import brake_env
    from baselines.fastpath import simulate_landing
    from baselines.pid import PIDPolicy
    from brake_env.landing import BrakeCampaign

    n_land = 10 if quick else 60
    camp = BrakeCampaign()
    rng = np.random.default_rng(0)
    simulate_landing(camp, rng, None, record=False)

    def fast(m):
        for _ in range(m):
            simulate_landing(camp, rng, None, record=False)

    t_fast = _best_time(fast, n_land, 3)
    env = gym.make(brake_env.ENV_ID)
    pid = PIDPolicy()
    env.reset(seed=0)

    def slow(m):
        for _ in range(m):
            obs, _ = env.reset()
            pid.reset()
            done = False
            while not done:
                obs, _, te, tr, _ = env.step(pid(obs))
                done = te or tr

    n_slow = max(3, n_land // 6)
    t_slow = _best_time(slow, n_slow, 2)
    out = [
        Figure(
            "PID landing, compiled fast path",
            t_fast * 1e3,
            "ms/landing",
            "PID landing, Python loop over gymnasium.make env + PIDPolicy",
            t_slow * 1e3,
            t_fast / t_slow,
            "random scenarios from the pool, nominal brake",
        )
    ]
    if quick:
        return out
    from baselines.lifetime import lifetime_length
    from train.lives import run_lifetime_with_hums

    t0 = time.perf_counter()
    n_landings = lifetime_length("nominal", 0)
    t_pid = time.perf_counter() - t0
    out.append(
        Figure(
            "nominal lifetime, PID only (lifetime_length)",
            t_pid * 1e3,
            "ms/lifetime",
            note=f"{n_landings} landings, {t_pid / n_landings * 1e3:.2f} ms each",
        )
    )
    run_lifetime_with_hums("nominal", 1, progress=False)  # warm-up (JIT of the monitor)
    t0 = time.perf_counter()
    run_lifetime_with_hums("nominal", 0, progress=False)
    t_hums = time.perf_counter() - t0
    out.append(
        Figure(
            "nominal lifetime with HUMS (run_lifetime_with_hums)",
            t_hums * 1e3,
            "ms/lifetime",
            "nominal lifetime, PID only",
            t_pid * 1e3,
            t_hums / t_pid,
            "same seed",
        )
    )
    return out


# ---- 5. brake lives in lockstep ------------------------------------------------------------------
def bench_lockstep(quick: bool) -> list[Figure]:
    """Nominal brake lives flown in lockstep (baselines.lockstep) against one by one, in one run:
    the PID alone on one core, and the Monte Carlo's lives with the HUMS on every core."""

    from baselines.lifetime import lifetime_length
    from baselines.lockstep import DEFAULT_LANES, Life, iter_lives
    from monitor import DetectorParams
    from train.backends import imap_unordered
    from train.montecarlo import _mc_chunk, _mc_task, mc_chunks

    n_pid = 2 if quick else 64
    list(iter_lives([Life("nominal", 0)], lanes=1, record=False, max_landings=2))  # (JIT caches)
    t0 = time.perf_counter()
    for _ in iter_lives([Life("nominal", s) for s in range(n_pid)], lanes=DEFAULT_LANES, record=False):
        pass
    t_lock = time.perf_counter() - t0
    n_one = max(2, n_pid // 8)
    t0 = time.perf_counter()
    for s in range(n_one):
        lifetime_length("nominal", s)
    t_one = (time.perf_counter() - t0) / n_one
    out = [
        Figure(
            f"{n_pid} nominal lives, PID only, lockstep ({DEFAULT_LANES} lanes, 1 core)",
            n_pid / t_lock,
            "lives/s",
            "one by one (lifetime_length)",
            1.0 / t_one,
            t_one * n_pid / t_lock,
            f"ratio = speed-up; one by one timed on {n_one} of the lives",
        )
    ]
    n_rec, cap = (4, 2) if quick else (64, 8)
    rec = [Life("nominal", s, max_landings=cap) for s in range(n_rec)]

    def recording(lanes):
        def run(m):
            for _ in range(m):
                for _ in iter_lives(rec, lanes=lanes):
                    pass

        return run

    t16, t64 = _best_times([(recording(DEFAULT_LANES), 1), (recording(64), 1)], 2 if quick else 5)
    out.append(
        Figure(
            f"{n_rec} nominal PID lives recording their traces, {DEFAULT_LANES} lanes (the default, 1 core)",
            n_rec * cap / t16,
            "landings/s",
            "the same, 64 lanes (one lane block)",
            n_rec * cap / t64,
            t64 / t16,
            f"ratio = speed-up; the first {cap} landings of each life; the same landings (see baselines.lockstep)",
        )
    )
    out.append(_hums_per_landing(rec, t16 / (n_rec * cap), 2 if quick else 5))
    cpus = os.cpu_count() or 1
    n = 2 if quick else 256
    tasks = [("nominal", "nominal", "", s, DetectorParams(), None) for s in range(n)]
    t0 = time.perf_counter()
    lock = [x for b in imap_unordered(_mc_chunk, mc_chunks(tasks, DEFAULT_LANES, cpus), processes=cpus) for x in b]
    t_mc_lock = time.perf_counter() - t0
    n_ref = n if quick else 64
    t0 = time.perf_counter()
    one = list(imap_unordered(_mc_task, tasks[:n_ref], processes=cpus))
    t_mc_one = time.perf_counter() - t0

    def strip(lives):
        return sorted(({k: v for k, v in x.items() if k != "elapsed_s"} for x in lives), key=lambda x: x["seed"])

    same = strip(lock)[:n_ref] == strip(one)
    rate, rate_one = n / t_mc_lock, n_ref / t_mc_one
    out.append(
        Figure(
            f"{n} nominal lives with HUMS, lockstep ({cpus} processes)",
            rate,
            "lives/s",
            f"one by one ({cpus} processes, the Monte Carlo's path before)",
            rate_one,
            rate / rate_one,
            f"ratio = speed-up; {'identical lives' if same else 'LIVES DIFFER'} (the {n_ref} timed both ways); "
            f"1,000 lives: {1000 / rate:.0f} s (target < 60 s; one by one {1000 / rate_one:.0f} s)",
        )
    )
    out += _bench_policy_lives(quick)
    return out


def _hums_per_landing(lives: list, flight_s: float, repeats: int) -> Figure:
    """The HUMS pipeline on each recorded landing of ``lives`` (one core; what a Monte Carlo life
    runs after each landing), taking the simulator's true pressure as the actuator replay where it
    is (the default) against running the replay; ``flight_s``: a landing's flight, for scale."""
    from baselines.lockstep import iter_lives
    from monitor import HUMSPipeline
    from train.lives import HumsLife

    landings = [(j, summ, res) for j, summ, res in iter_lives(lives) if summ is not None]

    def hums(take: bool):
        def run(m):
            for _ in range(m):
                pipes: dict[int, HumsLife] = {}
                for j, summ, res in landings:
                    if j not in pipes:
                        pipe = HUMSPipeline()
                        pipe._takes_replay = take
                        pipes[j] = HumsLife("nominal", j, pipeline=pipe)
                    pipes[j].add(summ, res)

        return run

    t_take, t_replay = _best_times([(hums(True), 1), (hums(False), 1)], repeats)
    n = len(landings)
    return Figure(
        f"HUMS per Monte Carlo landing ({n} recorded landings, 1 core)",
        1e3 * t_take / n,
        "ms/landing",
        "the same, the actuator replay run again",
        1e3 * t_replay / n,
        t_replay / t_take,
        f"ratio = speed-up; healthy actuators: the true pressure is the replay, bit for bit; "
        f"the landing's flight: {1e3 * flight_s:.2f} ms",
    )


def bench_substeps(quick: bool) -> list[Figure]:
    """What fewer physics sub-steps would buy (the physics-contract candidates of issue 26), in one
    run: the vector env at K = 1024 and PID lives that record their traces, at 5 sub-steps per
    control period (a 2 ms physics step) against the default 10. Speed only: a 5-sub-step landing
    is another trajectory (its stopping distance is within the 0.5 % of the Radau reference, see
    docs/model.md), and the shipped calibrations are fitted at 10."""
    import gymnasium as gym

    import brake_env
    from baselines.lockstep import DEFAULT_LANES, Life, iter_lives
    from brake_env.params import SimulationParams

    k = 64 if quick else 1024
    rep = 2 if quick else 5
    n = 20 if quick else 150
    runs, sims = [], {sub: SimulationParams(substeps=sub) for sub in (10, 5)}
    for sim in sims.values():
        venv = gym.make_vec(brake_env.ENV_ID, num_envs=k, vectorization_mode="vector_entry_point", sim=sim)
        venv.reset(seed=0)
        a = np.full((k, 1), STEP_ACTION, np.float32)

        def run(m, venv=venv, a=a):
            for _ in range(m):
                venv.step(a)

        run(10)
        runs.append((run, n))
    t10, t5 = _best_times(runs, rep)
    out = [
        Figure(
            f"vector env K={k}, 5 physics sub-steps",
            k / t5,
            "env-steps/s",
            "the same, 10 sub-steps (the default)",
            k / t10,
            t10 / t5,
            "ratio = speed-up; the kernel's default threading at this K",
        )
    ]
    n_lives, cap = (2, 2) if quick else (16, 12)
    steps = {}

    def lives_run(sub):
        def run(m):
            for _ in range(m):
                c = 0
                lives = [Life("nominal", s, sim=sims[sub], max_landings=cap) for s in range(n_lives)]
                for _, summ, _ in iter_lives(lives, lanes=DEFAULT_LANES):
                    if summ is not None:  # (its control steps)
                        c += round(summ["stopping_time_s"] / sims[sub].control_period)
                steps[sub] = c

        return run

    for sub in sims:
        lives_run(sub)(1)  # (JIT, and the count of control steps)
    t10, t5 = _best_times([(lives_run(10), 1), (lives_run(5), 1)], rep)
    out.append(
        Figure(
            f"{n_lives} nominal PID lives recording their traces, 5 physics sub-steps ({DEFAULT_LANES} lanes, 1 core)",
            t5 / steps[5] * 1e9,
            "ns/control step",
            "the same, 10 sub-steps (the default)",
            t10 / steps[10] * 1e9,
            t10 / steps[10] / (t5 / steps[5]),
            f"ratio = speed-up per control step; the first {cap} landings of each life, the HUMS not included",
        )
    )
    return out


def _bench_policy_lives(quick: bool) -> list[Figure]:
    """An SB3 model's brake lives with the HUMS (the shipped models/ppo_direct.zip; the first
    landing of each life): in lockstep (four lives per lane, a lane taking the next as one ends; the
    lanes in the compiled vector env, one batched prediction per step) against one by one
    (run_policy_lifetime), on one core."""
    from pathlib import Path

    from train.policy_lifetime import DEFAULT_POLICY_LANES, run_policy_lifetime, run_policy_lives

    model = Path("models/ppo_direct.zip")
    if not model.is_file():
        print(f"[lockstep: SB3 lives skipped, no {model} here (run from the repository)]", file=sys.stderr)
        return []
    lanes, n_one = (2, 1) if quick else (DEFAULT_POLICY_LANES, 16)
    lives = [("nominal", 1000 + s) for s in range(4 * lanes)]
    run_policy_lifetime(str(model), "nominal", 999, max_landings=1)  # (imports, model load, JIT caches)
    for _ in run_policy_lives(str(model), [("nominal", 998), ("nominal", 999)], lanes=2, max_landings=1):
        pass  # (and the vector env's kernels)
    t0 = time.perf_counter()
    for _ in run_policy_lives(str(model), lives, lanes=lanes, max_landings=1):
        pass
    t_lock = (time.perf_counter() - t0) / len(lives)
    t0 = time.perf_counter()
    for _, seed in lives[:n_one]:
        run_policy_lifetime(str(model), "nominal", seed, max_landings=1)
    t_one = (time.perf_counter() - t0) / n_one
    return [
        Figure(
            f"{len(lives)} landings of an SB3 model (ppo_direct) with HUMS, lockstep ({lanes} lanes, 1 core)",
            1.0 / t_lock,
            "landings/s",
            "one by one (run_policy_lifetime)",
            1.0 / t_one,
            t_one / t_lock,
            f"ratio = speed-up; the first landing of each life, one by one timed on {n_one} of them; a nominal "
            f"life (about 300 landings): {300 * t_lock:.0f} s in lockstep, {300 * t_one:.0f} s alone",
        )
    ]


# ---- 6. Ray backend ----------------------------------------------------------------------------
def bench_ray(quick: bool) -> list[Figure]:
    """N nominal brake lives with the HUMS (the Monte Carlo's task) on the local backend (fork
    processes) and on Ray tasks (a local Ray instance of as many CPUs, started before the clock)."""
    try:
        import ray
    except ImportError:
        print("[ray: skipped, Ray not installed (pip install 'aircraft-brake-gym[ray]')]", file=sys.stderr)
        return []

    from monitor import DetectorParams
    from train.backends import imap_unordered, ray_init
    from train.montecarlo import _mc_task

    n = 2 if quick else 200
    cpus = os.cpu_count() or 1
    tasks = [("nominal", "nominal", "", s, DetectorParams(), None) for s in range(n)]
    # the local backend first: once Ray runs in this process, its pools start by forkserver
    # (train.backends.pool_context), which would add their start to the local wall time
    t0 = time.perf_counter()
    local = list(imap_unordered(_mc_task, tasks, "local", processes=cpus))
    t_local = time.perf_counter() - t0
    started = not ray.is_initialized()  # (an instance already running, e.g. a test's, stays up)
    t0 = time.perf_counter()
    ray_init(None, cpus)
    t_start = time.perf_counter() - t0
    list(imap_unordered(_mc_task, tasks[:cpus], "ray"))  # warm the workers (imports, JIT caches)
    t0 = time.perf_counter()
    remote = list(imap_unordered(_mc_task, tasks, "ray"))
    t_ray = time.perf_counter() - t0
    if started:
        ray.shutdown()

    def strip(lives):
        return sorted(({k: v for k, v in x.items() if k != "elapsed_s"} for x in lives), key=lambda x: x["seed"])

    same = strip(local) == strip(remote)
    return [
        Figure(
            f"{n} nominal lives with HUMS, Ray tasks (local instance, {cpus} CPUs)",
            n / t_ray,
            "lives/s",
            f"same lives, local backend ({cpus} fork processes)",
            n / t_local,
            t_ray / t_local,
            f"ratio = Ray wall / local wall (overhead {100 * (t_ray / t_local - 1):+.0f} %); "
            f"{'identical lives' if same else 'LIVES DIFFER'}; Ray start {t_start:.1f} s not counted",
        )
    ]
