"""``brake speed``'s env rows: the single env's step against CartPole's, the batched vector env
against CartPole's vector env and the Python loop, threaded and serial."""

from __future__ import annotations

import numpy as np

from .base import ENDS_ACTIONS, STEP_ACTION, VECTOR_SIZES, Figure, _best_times
from .startup import _ACTIVE_PROBE, _probe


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
