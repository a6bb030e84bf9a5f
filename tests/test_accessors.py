"""brake_env's public readouts (``BrakeCampaign.time`` ..., the vector env's ``times`` ...) serve the
wrappers and lifetime tools, which no longer index brake_env's raw kernel arrays."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.vector import AircraftBrakeVectorEnv

ROOT = Path(__file__).resolve().parents[1]
KERNEL_ABI = {"baselines/fastpath.py", "baselines/lockstep.py", "train/fuzzing.py"}
"""Compiled fast paths that run the kernels on the layout itself (the documented kernel ABI), and
the fuzzer, which compares the whole batch state before and after a refused step."""


def test_campaign_readouts_are_the_kernel_state():
    env = AircraftBrakeEnv(scenario="heavy/wet_asphalt")
    env.reset(seed=3)
    c = env.campaign
    assert (c.time, c.current, c.brake_torque, c.gamma_increment) == (0.0, 0.0, 0.0, 0.0)
    for _ in range(30):
        env.step(np.array([-0.5], np.float32))
    s = c.state
    assert c.time == s[K.S_T] > 0.0 and c.current == s[K.S_CURRENT] > 0.0
    assert c.brake_torque == s[K.S_TB] > 0.0 and c.gamma_increment == s[K.S_GAMMA] > 0.0
    assert all(type(x) is float for x in (c.time, c.current, c.brake_torque, c.gamma_increment))


def test_vector_readouts_are_read_only_views_of_every_sub_env():
    venv = AircraftBrakeVectorEnv(3, scenario="heavy/wet_asphalt", parallel=False)
    venv.reset(seed=0)
    t, i, tb = venv.times, venv.currents, venv.brake_torques
    for _ in range(5):
        venv.step(np.full((3, 1), -0.5, np.float32))
    for k, e in enumerate(venv.envs):  # the views follow the steps (no copy)
        c = e.campaign
        assert (t[k], i[k], tb[k]) == (c.time, c.current, c.brake_torque)
    assert t.shape == (3,) and t[0] > 0.0
    for arr in (t, i, tb):
        with pytest.raises(ValueError):
            arr[0] = 1.0
    assert venv.S.flags.writeable  # (the kernels still write the batch state)


def test_other_packages_read_no_raw_kernel_state():
    pattern = re.compile(r"\.state\[|\bK\.S_|kernels\.S_|from brake_env\.kernels import [^\n]*\bS_|\.S\[|\bvenv\.S\b")
    bad = []
    for pkg in ("baselines", "monitor", "train"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel in KERNEL_ABI:
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if pattern.search(line):
                    bad.append(f"{rel}:{n}: {line.strip()}")
    assert bad == []
