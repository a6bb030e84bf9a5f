"""The library of ``brake speed``: speed of the env, the batched vector env, the SB3 adapter and the fast paths.

Every figure is measured in this one process and run next to its reference
(CartPole, DummyVecEnv, the Python env loop, ...), so ratios compare like with
like on the same machine at the same moment. Timings are the best of several
repeats (the least disturbed by other processes). Prints a markdown table;
``--json PATH`` also writes ``{"machine": ..., "command": ..., "results": [...]}``
with one entry per figure: name, value, unit, reference, reference_value, ratio.

    brake speed [--json PATH] [--quick]

``--quick`` shrinks every measurement and skips the whole-lifetime runs, the cold-cache
JIT probes, the spinning-threads row and the SBX rows (a smoke test of the command, not a
measurement).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from brake_env import cli

from .algos import no_log_folder

VECTOR_SIZES = (16, 256, 1024, 4096)
STEP_ACTION = -1.0
"""Constant action of the step-rate figures: brake released, so no landing ends during the
measurement and the figure is the step itself. (A constant *braking* command would let the
pressure rate decay into subnormal floats after a few seconds, which slows the physics about
3x: see docs/speed.md.)"""
ENDS_ACTIONS = (-1.0, 0.0)
"""Range of the uniform random actions (fresh every step, like an untrained policy) of the
figure *with* landing ends: many landings lock within a second, and each end costs a Python
reset (pack_params, summary, info) of that sub-env."""


@dataclass
class Figure:
    name: str
    value: float
    unit: str
    reference: str | None = None
    reference_value: float | None = None
    ratio: float | None = None
    note: str = ""


def _best_time(fn: Callable[[int], None], n: int, repeats: int) -> float:
    """Best wall time of ``fn(n)`` over ``repeats`` runs, divided by n (seconds per unit)."""
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t)
    return best / n


def _best_times(runs: list[tuple[Callable[[int], None], int]], repeats: int) -> list[float]:
    """Best time per unit of each ``(fn, n)``, the runs interleaved round-robin.

    Interleaving spreads a burst of load from other processes over all the runs
    instead of charging it to whichever was being measured, so ratios stay fair.
    """
    best = [float("inf")] * len(runs)
    for _ in range(repeats):
        for j, (fn, n) in enumerate(runs):
            t = time.perf_counter()
            fn(n)
            best[j] = min(best[j], (time.perf_counter() - t) / n)
    return best


def machine_info() -> dict:
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        threading_layer = numba.threading_layer()
    except ValueError:
        threading_layer = "not initialized"
    import gymnasium
    import stable_baselines3
    import torch

    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "numba_threading_layer": threading_layer,
        "torch_threads": torch.get_num_threads(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "gymnasium": gymnasium.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "platform": platform.platform(),
    }


# ---- 1. single env step ---------------------------------------------------------------
def bench_single_step(quick: bool) -> list[Figure]:
    import gymnasium as gym

    import brake_env

    def stepper(env, action):
        env.reset(seed=0)

        def run(n):
            step, reset = env.step, env.reset
            for _ in range(n):
                _, _, te, tr, _ = step(action)
                if te or tr:
                    reset()

        return run

    brake = gym.make(brake_env.ENV_ID)
    cart = gym.make("CartPole-v1")
    n, rep = (2000, 2) if quick else (30000, 5)
    fb = stepper(brake, np.array([STEP_ACTION], np.float32))
    fc = stepper(cart, 1)
    fb(200)
    fc(200)
    tb, tc = _best_times([(fb, n), (fc, n)], rep)
    sub = brake.unwrapped.sim.substeps
    return [
        Figure(
            "single env step",
            tb * 1e6,
            "us/step",
            "gymnasium.make('CartPole-v1') step",
            tc * 1e6,
            tb / tc,
            f"{sub} physics sub-steps per control step; target ratio <= 1",
        )
    ]


# ---- 2. batched vector env ------------------------------------------------------------------
def bench_vector(quick: bool) -> list[Figure]:
    import gymnasium as gym

    import brake_env
    from brake_env.vector import PARALLEL_MIN_ENVS

    out = []
    sizes = (16, 256) if quick else VECTOR_SIZES
    rep = 2 if quick else 5
    for k in sizes:
        budget = 0.05 if quick else 0.2  # seconds per repeat, about
        n = max(10, int(budget / (k * 0.4e-6 + 30e-6)))
        cart = gym.make_vec("CartPole-v1", num_envs=k, vectorization_mode="vector_entry_point")
        cart.reset(seed=0)
        ca = np.ones(k, dtype=np.int64)

        def run_cart(m, cart=cart, ca=ca):
            for _ in range(m):
                cart.step(ca)

        runs = [(run_cart, n)]
        for parallel in (False, True):
            venv = gym.make_vec(
                brake_env.ENV_ID, num_envs=k, vectorization_mode="vector_entry_point", parallel=parallel
            )
            venv.reset(seed=0)
            a = np.full((k, 1), STEP_ACTION, np.float32)

            def run(m, venv=venv, a=a):
                for _ in range(m):
                    venv.step(a)

            runs.append((run, n))
            sub = venv.unwrapped.sim.substeps
        with_ends = k == 1024 or (quick and k == sizes[-1])
        if with_ends:
            venv = gym.make_vec(brake_env.ENV_ID, num_envs=k, vectorization_mode="vector_entry_point")
            venv.reset(seed=0)
            acts = np.random.default_rng(0).uniform(*ENDS_ACTIONS, (64, k, 1)).astype(np.float32)
            ends = [0, 0]

            def run_ends(m, venv=venv, acts=acts, ends=ends, k=k):
                for j in range(m):
                    _, _, te, tr, _ = venv.step(acts[j % 64])
                    ends[0] += int(np.count_nonzero(te | tr))
                ends[1] += m * k

            runs.append((run_ends, n))
        for fn, _ in runs:
            fn(10)  # warm-up
        measured = _best_times(runs, rep)
        tc, times = measured[0], {False: measured[1], True: measured[2]}
        auto = k >= PARALLEL_MIN_ENVS and times[True] < float("inf")
        t = times[auto]
        out.append(
            Figure(
                f"vector env K={k}",
                k / t,
                "env-steps/s",
                f"CartPoleVectorEnv K={k}",
                k / tc,
                tc / t,
                f"{'threaded' if auto else 'serial'} kernel (the default at this K); target ratio >= 0.25 at K=1024",
            )
        )
        out.append(Figure(f"physics sub-steps/s K={k}", k * sub / t, "sub-steps/s", note=f"{sub} per env-step"))
        out.append(
            Figure(
                f"threaded kernel speed-up K={k}",
                times[False] / times[True],
                "x",
                "serial kernel",
                k / times[False],
                times[False] / times[True],
                f"env-steps/s threaded {k / times[True]:.3g} vs serial {k / times[False]:.3g}",
            )
        )
        if k == 1024 and not quick:
            r = _probe(
                _ACTIVE_PROBE.replace("__K__", str(k)).replace("__N__", str(n)), None, {"OMP_WAIT_POLICY": "ACTIVE"}
            )
            out.append(
                Figure(
                    f"vector env K={k}, threaded, OMP_WAIT_POLICY=ACTIVE",
                    k / r["t"],
                    "env-steps/s",
                    f"CartPoleVectorEnv K={k} (same subprocess)",
                    k / r["t_cart"],
                    r["t_cart"] / r["t"],
                    "spinning OpenMP threads: for dedicated cores only (see docs/speed.md)",
                )
            )
        if with_ends:
            t_e = measured[3]
            out.append(
                Figure(
                    f"vector env K={k}, random actions, with landing ends",
                    k / t_e,
                    "env-steps/s",
                    f"CartPoleVectorEnv K={k}",
                    k / tc,
                    tc / t_e,
                    f"actions uniform in {list(ENDS_ACTIONS)}: {1e3 * ends[0] / ends[1]:.2g} landing ends "
                    "per 1000 env-steps",
                )
            )
    return out


# ---- 3. PPO through SB3 -------------------------------------------------------------------
def bench_ppo(quick: bool) -> list[Figure]:
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    import brake_env
    from train.sb3_vec import BrakeSB3VecEnv

    n_steps = 32 if quick else 64
    rollouts = 1 if quick else 3
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # brake-train's default: small MLPs, no oversubscription with the env

    def steps_per_s(venv) -> float:
        n = venv.num_envs
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=n_steps,
            batch_size=n * n_steps // 4,
            n_epochs=4,
            seed=0,
            device="cpu",
            verbose=0,
        )
        no_log_folder(model)
        model.learn(n * n_steps)  # warm-up rollout and update
        best = 0.0
        for _ in range(1 if quick else 2):
            t0, s0 = time.perf_counter(), model.num_timesteps
            model.learn(rollouts * n * n_steps, reset_num_timesteps=False)
            best = max(best, (model.num_timesteps - s0) / (time.perf_counter() - t0))
        venv.close()
        return best

    dummy = steps_per_s(DummyVecEnv([lambda: gym.make(brake_env.ENV_ID) for _ in range(8)]))
    out = [
        Figure(
            "PPO DummyVecEnv(8 single envs)",
            dummy,
            "steps/s",
            note=f"n_steps={n_steps}, n_epochs=4, 4 minibatches per epoch, MlpPolicy, CPU, 1 torch thread",
        )
    ]
    for k in (8, 64):
        v = steps_per_s(BrakeSB3VecEnv(k, seed=0))
        out.append(
            Figure(
                f"PPO adapter {k} envs",
                v,
                "steps/s",
                "PPO DummyVecEnv(8 single envs)",
                dummy,
                v / dummy,
                "same PPO settings; target ratio >= 2 at 64 envs" if k == 64 else "same PPO settings",
            )
        )
    # the agent configurations of v1 at the direct configuration's scale (64 envs), in this run:
    # the PID under the agent and the drawn brake ages inside the batched adapter
    from stable_baselines3.common.env_util import make_vec_env

    from train.envs import make_env

    age = {"low": 0.0, "high": 0.9, "every": 5}
    direct = steps_per_s(BrakeSB3VecEnv(64, seed=0, version=1))
    out.append(Figure("PPO v1 direct, adapter 64 envs", direct, "steps/s", note="the reference of the rows below"))
    configs = [("slip", {"action_mode": "slip"}), ("residual", {"action_mode": "residual"}),
               ("direct + brake age", {"brake_age": age}),
               ("direct + health obs + brake age", {"brake_age": age, "health_obs": True})]  # fmt: skip
    for name, kw in configs[:1] if quick else configs:
        v = steps_per_s(BrakeSB3VecEnv(64, seed=0, version=1, **kw))
        out.append(Figure(f"PPO v1 {name}, adapter 64 envs", v, "steps/s", "PPO v1 direct, adapter 64 envs",
                          direct, v / direct, "same PPO settings; target ratio >= 0.8"))  # fmt: skip
    out += _ppo_direct_recipe(quick)
    if not quick:
        out += _recurrent_vs_ppo()
    if not quick:  # what the slip configuration trained on before: a DummyVecEnv of wrapped single envs
        v = steps_per_s(make_vec_env(lambda: make_env("slip", "v1"), n_envs=64, seed=0))
        out.append(Figure("PPO v1 slip, DummyVecEnv 64 envs", v, "steps/s", "PPO v1 direct, adapter 64 envs",
                          direct, v / direct, "the wrappers over single envs (before the batched modes)"))  # fmt: skip
    torch.set_num_threads(threads)
    return out


def _ppo_direct_recipe(quick: bool) -> list[Figure]:
    """``brake train --action-mode direct``'s recipe (``ppo_direct.yml``: 64 envs, VecNormalize,
    n_steps 64, batch 1024, 10 epochs) with the multi-tensor optimizer steps ``brake train`` uses
    (:mod:`train.optim`) against SB3's default loop, the two models taking turns (best of two
    rounds); their parameters are compared afterwards (the same updates, bit for bit)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config, schedules
    from train.optim import use_foreach
    from train.sb3_vec import BrakeSB3VecEnv

    hp = schedules(dict(load_config("ppo_direct").hyperparams))

    def model(fast: bool):  # (constructing one seeds torch's global generator: build it just before it learns)
        venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(64, seed=0, version=1)), gamma=hp.get("gamma", 0.99))
        m = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp)
        no_log_folder(m)
        if fast:
            use_foreach(m)
        return m

    params, rates, trained = [], [], []
    for fast in (False, True):  # the same updates: rollouts of each, one model after the other
        m = model(fast)
        t0 = time.perf_counter()
        m.learn(4096 if quick else 2 * 4096)
        rates.append(m.num_timesteps / (time.perf_counter() - t0))
        params.append(torch.cat([p.detach().flatten() for p in m.policy.parameters()]))
        trained.append(m)
    same = torch.equal(*params)
    if quick:  # (the rates of the one rollout each above)
        loop, fast, models = *rates, trained
    else:  # the timing: two fresh models taking turns
        for m in trained:
            m.get_env().close()
        models = [model(False), model(True)]
        loop, fast = _learn_rates(models, 4096, 4 * 4096, 2)
    opt = models[0].policy.optimizer  # one Adam step of the recipe's policy (its last gradients), alone, both ways

    def step(n: int, foreach: bool = False) -> None:
        for g in opt.param_groups:
            g["foreach"] = foreach
        for _ in range(n):
            opt.step()

    n = 200 if quick else 2000
    step_loop, step_fast = (1e6 * t for t in _best_times([(step, n), (lambda k: step(k, True), n)], 5))
    for m in models:
        m.get_env().close()
    return [
        Figure("PPO v1 direct recipe (ppo_direct.yml), adapter 64 envs, SB3's loop optimizer", loop, "steps/s",
               note="n_steps 64, batch 1024, 10 epochs, VecNormalize, 1 torch thread: brake train before train.optim"),
        Figure("PPO v1 direct recipe (ppo_direct.yml), adapter 64 envs, foreach optimizer", fast, "steps/s",
               "SB3's loop optimizer, same recipe", loop, None if quick else fast / loop,
               f"brake train's optimizers (train.optim); parameters bit for bit the loop's: {same}"
               + ("; --quick: one rollout each, first-call costs included, no ratio" if quick else "")),
        Figure("Adam step of the direct recipe's policy, foreach", step_fast, "us", "the same step, SB3's loop",
               step_loop, step_fast / step_loop, "one optimizer step alone (40 per rollout of 4096 steps)"),
    ]  # fmt: skip


def _recurrent_vs_ppo() -> list[Figure]:
    """sb3-contrib's RecurrentPPO (``ppo_lstm_direct.yml``: 32 envs, 128 steps, batch 1024, 5
    epochs, a 64-unit LSTM) against PPO with the same rollout and update settings and network
    (no LSTM), on the batched adapter with VecNormalize, the two taking turns."""
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config, schedules
    from train.optim import use_foreach
    from train.sb3_vec import BrakeSB3VecEnv

    cfg = load_config("ppo_lstm_direct")
    hp = schedules(dict(cfg.hyperparams))
    ff = {**hp, "policy_kwargs": {"net_arch": hp.get("policy_kwargs", {}).get("net_arch", [64, 64])}}
    models = []
    for cls, kw, policy in ((PPO, ff, "MlpPolicy"), (RecurrentPPO, hp, "MlpLstmPolicy")):
        venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(cfg.n_envs, seed=0, version=1, history=1)), gamma=0.99)
        m = cls(policy, venv, seed=0, device="cpu", verbose=0, **kw)
        no_log_folder(m)
        use_foreach(m)
        models.append(m)
    chunk = cfg.n_envs * int(hp.get("n_steps", 128))
    ppo, rec = _learn_rates(models, chunk, chunk, 2)
    for m in models:
        m.get_env().close()
    return [
        Figure("PPO, ppo_lstm_direct.yml's settings without the LSTM, adapter 32 envs", ppo, "steps/s",
               note="n_steps 128, batch 1024, 5 epochs, 64 x 64 MLP, VecNormalize, 1 torch thread"),
        Figure("RecurrentPPO, ppo_lstm_direct.yml, adapter 32 envs", rec, "steps/s", "PPO, same settings", ppo,
               rec / ppo, "64-unit LSTM: at this rate the direct recipe's 2M steps take 2M / value seconds per seed"),
    ]  # fmt: skip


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
    import os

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
    import os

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


# ---- 6b. validation passes ---------------------------------------------------------------------
def bench_validation(quick: bool) -> list[Figure]:
    """One validation pass (``train.validation.fly``, the 96 landings every ``--eval-every``
    training pass flies) of the shipped ``models/ppo_direct`` and ``models/ppo_direct_health``,
    against the loop before in the same run: ``model.predict`` on every step and every sub-env
    stepped until the last landing ends (the same landings, checked)."""
    from pathlib import Path

    import torch
    from stable_baselines3 import PPO

    from train.policies import load_policy
    from train.validation import _fly_reset, model_predictor, reset_validation, score, validation_vec_env

    out: list[Figure] = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # (brake train's default, as in its validation passes)
    try:
        for name in ("ppo_direct",) if quick else ("ppo_direct", "ppo_direct_health"):
            path = Path("models") / f"{name}.zip"
            if not path.exists():
                print(f"[validation: {path} not found, row skipped]", file=sys.stderr)
                continue
            pol = load_policy(str(path))
            model = PPO.load(str(path), device="cpu")  # (unpatched: predict walks the modules per call)
            settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
            venv = validation_vec_env(settings)

            def run(predict, park, venv=venv, norm=pol.normalize):
                t0 = time.perf_counter()
                lands = _fly_reset(lambda o, st, start: predict(norm(o), st, start), venv, reset_validation(venv), park)
                return time.perf_counter() - t0, json.dumps(score(lands), sort_keys=True)

            def before(o, st, start, model=model):
                return model.predict(o, state=st, episode_start=start, deterministic=True)

            t_ref, ref = run(before, False)
            t_new, new = run(model_predictor(model), True)
            n = venv.num_envs
            out.append(Figure(
                f"validation pass ({n} landings), {name}", n / t_new, "landings/s",
                "the loop before (model.predict, no parking)", n / t_ref, t_ref / t_new,
                f"ratio = speed-up; {t_new:.2f} s vs {t_ref:.2f} s; "
                + ("identical landings" if new == ref else "LANDINGS DIFFER"),
            ))  # fmt: skip
            venv.close()
    finally:
        torch.set_num_threads(threads)
    return out


# ---- 7. import and JIT -----------------------------------------------------------------------
_IMPORT_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import gymnasium as gym
import brake_env
t1 = time.perf_counter()
env = gym.make(brake_env.ENV_ID)
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
t2 = time.perf_counter()
venv = gym.make_vec(brake_env.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", parallel=False)
venv.reset(seed=0)
venv.step(np.zeros((2, 1), np.float32))
t3 = time.perf_counter()
venv = gym.make_vec(brake_env.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", parallel=True)
venv.reset(seed=0)
venv.step(np.zeros((2, 1), np.float32))
t4 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first_step": t2 - t1, "vector_serial": t3 - t2, "vector_threaded": t4 - t3}))
"""

_ACTIVE_PROBE = r"""
import json, time
import numpy as np
import gymnasium as gym
import brake_env
venv = gym.make_vec(brake_env.ENV_ID, num_envs=__K__, vectorization_mode="vector_entry_point", parallel=True)
cart = gym.make_vec("CartPole-v1", num_envs=__K__, vectorization_mode="vector_entry_point")
venv.reset(seed=0)
cart.reset(seed=0)
a = np.full((__K__, 1), -1.0, np.float32)
ca = np.ones(__K__, dtype=np.int64)
def run(env, act):
    t = time.perf_counter()
    for _ in range(__N__):
        env.step(act)
    return (time.perf_counter() - t) / __N__
for _ in range(10):
    venv.step(a)
    cart.step(ca)
tv, tc = [], []
for _ in range(5):  # interleaved, best of 5
    tv.append(run(venv, a))
    tc.append(run(cart, ca))
print(json.dumps({"t": min(tv), "t_cart": min(tc)}))
"""

_CARTPOLE_PROBE = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
import gymnasium as gym
t1 = time.perf_counter()
env = gym.make("CartPole-v1")
env.reset(seed=0)
env.step(0)
t2 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first_step": t2 - t1}))
"""


def _probe(code: str, cache_dir: str | None, extra_env: dict | None = None) -> dict:
    env = dict(os.environ)
    env.update(extra_env or {})
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    return json.loads(r.stdout.strip().splitlines()[-1])


def bench_import(quick: bool) -> list[Figure]:
    cart = min((_probe(_CARTPOLE_PROBE, None) for _ in range(1 if quick else 3)), key=lambda d: d["import"])
    if quick:  # the project's own numba cache, no cold compile
        cold, warm = None, _probe(_IMPORT_PROBE, None)
    else:
        with tempfile.TemporaryDirectory(prefix="brake-bench-numba-") as d:
            cold = _probe(_IMPORT_PROBE, d)  # empty numba cache: everything compiles
            warms = [_probe(_IMPORT_PROBE, d) for _ in range(3)]
            warm = min(warms, key=lambda x: x["import"] + x["first_step"])
    cart_total = cart["import"] + cart["first_step"]
    warm_total = warm["import"] + warm["first_step"]
    ms = 1e3
    figs = [
        Figure(
            "import brake_env",
            warm["import"] * ms,
            "ms",
            "import gymnasium",
            cart["import"] * ms,
            warm["import"] / cart["import"],
            "fresh interpreter; includes numpy, gymnasium, numba",
        ),
        Figure(
            "first make+reset+step, warm numba cache",
            warm["first_step"] * ms,
            "ms",
            "CartPole-v1 make+reset+step",
            cart["first_step"] * ms,
            warm["first_step"] / cart["first_step"],
        ),
        Figure(
            "import + first step, warm cache",
            warm_total * ms,
            "ms",
            "CartPole-v1 import + first step",
            cart_total * ms,
            warm_total / cart_total,
            "target < 1000 ms",
        ),
    ]
    if cold is None:
        return figs
    figs.insert(
        1,
        Figure(
            "first make+reset+step, cold numba cache (JIT)",
            cold["first_step"] * ms,
            "ms",
            "same, warm cache",
            warm["first_step"] * ms,
            cold["first_step"] / warm["first_step"],
        ),
    )
    figs += [
        Figure(
            "vector env first step (serial kernel), cold cache",
            cold["vector_serial"] * ms,
            "ms",
            "same, warm cache",
            warm["vector_serial"] * ms,
            cold["vector_serial"] / warm["vector_serial"],
            "after the single env compiled the shared kernels",
        ),
        Figure(
            "vector env first step (threaded kernel), cold cache",
            cold["vector_threaded"] * ms,
            "ms",
            "same, warm cache",
            warm["vector_threaded"] * ms,
            cold["vector_threaded"] / warm["vector_threaded"],
        ),
    ]
    return figs


# ---- 8. SBX (JAX) against SB3 --------------------------------------------------------------------
_SBX_CHILD = "import json; from train.speed import sbx_figures; print(json.dumps(sbx_figures()))"


def bench_sbx(quick: bool) -> list[Figure]:
    """SBX's SAC and PPO (JAX) against SB3's (PyTorch, 1 thread as ``brake train``), the same
    settings on the batched adapter with VecNormalize, each pair measured in one child process
    (jax must not share a process with the Ray row's local instance). Skipped by ``--quick``:
    compiling the JAX updates is most of a short run."""
    import importlib.util

    if quick:
        print("[sbx: skipped by --quick (the JAX updates compile for seconds)]", file=sys.stderr)
        return []
    if importlib.util.find_spec("sbx") is None:
        print("[sbx: skipped, SBX not installed (pip install 'aircraft-brake-gym[sbx]')]", file=sys.stderr)
        return []
    r = subprocess.run([sys.executable, "-c", _SBX_CHILD], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"the SBX measurement failed:\n{r.stderr[-3000:]}")
    return [Figure(**d) for d in json.loads(r.stdout.strip().splitlines()[-1])]


def _learn_rates(models: list, warm: int, chunk: int, rounds: int) -> list[float]:
    """Best steps/s of ``model.learn(chunk)`` for each model after a ``warm``-step warm-up (the
    replay buffer past ``learning_starts``, the updates compiled), the models taking turns."""
    for m in models:
        m.learn(warm)
    best = [0.0] * len(models)
    for _ in range(rounds):
        for j, m in enumerate(models):
            t0, s0 = time.perf_counter(), m.num_timesteps
            m.learn(chunk, reset_num_timesteps=False)
            best[j] = max(best[j], (m.num_timesteps - s0) / (time.perf_counter() - t0))
    return best


def sbx_figures() -> list[dict]:
    """The figures of :func:`bench_sbx` (run in its child process): SAC with SB3's defaults at 64
    envs and with ``sac_direct.yml``'s settings, PPO with ``ppo_direct.yml``'s."""
    import sbx
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config
    from train.sb3_vec import BrakeSB3VecEnv

    torch.set_num_threads(1)  # brake-train's default

    def pair(name: str, cfg: str, n: int, hp: dict, warm: int, chunk: int, note: str) -> dict:
        models = []
        for cls in (getattr(sb3, name), getattr(sbx, name)):
            venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(n, seed=0, version=1)), gamma=0.99)
            models.append(cls("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp))
            no_log_folder(models[-1])
        ref, v = _learn_rates(models, warm, chunk, 2)
        label = f"SBX {name} vs SB3 {name}, {cfg}, adapter {n} envs"
        return asdict(Figure(label, v, "steps/s", f"SB3 {name}, same settings", ref, v / ref, note))

    sac = dict(load_config("sac_direct").hyperparams)
    ppo = dict(load_config("ppo_direct").hyperparams)
    starts = {"learning_starts": 1024}  # (the measurement's warm-up; sac_direct's is 10000)
    xla = "XLA's default threads"
    return [
        pair("SAC", "SB3's defaults (1 gradient step per vec step)", 64, {**starts, "buffer_size": 100_000},
             4096, 6400, f"batch 256, train_freq 1, gradient_steps 1, VecNormalize; torch 1 thread, {xla}"),
        pair("SAC", "sac_direct.yml", 16, {**sac, **starts}, 2048, 1600,
             f"train_freq 1, gradient_steps 4 per 16 transitions, batch 256; torch 1 thread, {xla}"),
        pair("PPO", "ppo_direct.yml", 64, ppo, 4096, 3 * 4096,
             f"n_steps 64, batch 1024, 10 epochs; torch 1 thread, {xla}"),
    ]  # fmt: skip


# ---- report ----------------------------------------------------------------------------------
def _fmt(x: float | None) -> str:
    if x is None:
        return ""
    if abs(x) >= 1e5:
        return f"{x:.3g}"
    if abs(x) >= 100:
        return f"{x:.0f}"
    if abs(x) >= 10:
        return f"{x:.1f}"
    return f"{x:.3g}"


def markdown_table(figs: list[Figure]) -> str:
    cols = [
        ("name", "figure", ""),
        ("value", "value", _fmt),
        ("unit", "unit", ""),
        ("reference", "reference", ""),
        ("reference_value", "reference value", _fmt),
        ("ratio", "ratio", _fmt),
        ("note", "notes", ""),
    ]
    return cli.markdown_table([asdict(f) for f in figs], cols)


SECTIONS = {
    "single": bench_single_step,
    "vector": bench_vector,
    "ppo": bench_ppo,
    "fastpath": bench_fastpath,
    "lockstep": bench_lockstep,
    "substeps": bench_substeps,
    "import": bench_import,
    "ray": bench_ray,
    "validation": bench_validation,
    "sbx": bench_sbx,
}
