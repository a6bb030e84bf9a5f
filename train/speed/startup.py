"""``brake speed``'s start-up rows: importing the kit and the kernels' JIT compile, in fresh
processes with a cold and a warm cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from .base import Figure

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
