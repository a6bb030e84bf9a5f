"""Run-to-failure with any controller: the brake life a policy gives, with the HUMS pipeline.

``brake-lifetime --policy MODEL.zip`` (or ``zero``, ``full``, ``random``, ``pid-env``)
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
from typing import Any

import numpy as np

from brake_env import kernels as K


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
    """One brake life under ``policy`` (see :func:`train.common.load_policy`: a model runs in the
    mode and normalization of its metadata; ``pid-env`` = the PID through the env); stops at end of
    life or after ``max_landings`` (``life_landings`` is then None).
    """
    from monitor import HUMSPipeline
    from monitor.observer import bench_mu_b_mean
    from monitor.wrappers import HUMSWrapper

    from .common import load_policy
    from .lifetime_record import PROFILES, append_landing, fault_onset, finish_record, new_record

    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    if max_landings < 1:
        raise ValueError("max_landings must be >= 1")
    builtin = policy == "pid-env" or not str(policy).endswith(".zip")
    # the paper's run-to-failure: landings drawn from its 32 scenarios; built-in policies fly v0
    # (so "pid-env" is the compiled PID lifetime bit for bit), a model flies the env it was trained on
    env_version = env or ("v0" if builtin else None)
    pol = load_policy("pid" if policy == "pid-env" else policy, algo, seed, action_mode, vecnormalize, env_version)
    act, reset_policy = pol, pol.reset
    from brake_env.faults import parse_faults

    fs = parse_faults(faults)
    pipe = HUMSPipeline(detector_params=detector_params)
    env = HUMSWrapper(pol.make_env(profile=profile, split="paper32", faults=fs), pipeline=pipe)
    camp = env.unwrapped.campaign
    kb = camp.model.brake.torque_gain
    rec = new_record()
    rec.update(stopping_distance_m=[], end_reason=[])
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=max_landings, desc=f"{policy} {profile} seed {seed}", unit="landing", file=sys.stderr)
    t0 = time.perf_counter()
    obs, _ = env.reset(seed=seed)
    worn = False
    while len(rec["flag"]) < max_landings:
        reset_policy()
        torque, p_meas = [camp.state[K.S_TB]], [camp.last_measurement[2]]
        while True:
            obs, _, te, tr, info = env.step(act(obs))
            torque.append(camp.state[K.S_TB])
            p_meas.append(camp.last_measurement[2])
            if te or tr:
                break
        s = info["landing"]
        mu_true = bench_mu_b_mean(np.array(torque), np.array(p_meas), kb, pipe.observer.params)
        append_landing(rec, s, info["hums"], mu_true)
        rec["stopping_distance_m"].append(s["stopping_distance_m"])
        rec["end_reason"].append(s["end_reason"])
        if bar is not None:
            bar.update(1)
        if camp.brake.worn_out:
            worn = True
            break
        obs, _ = env.reset()
    if bar is not None:
        bar.close()
    n = len(rec["flag"])
    out: dict[str, Any] = {"policy": policy, "action_mode": pol.action_mode}
    out.update(finish_record(rec, profile, seed, fault_onset(profile, fs), pipe.detector, t0))
    out["faults"], out["fault_names"] = fs.spec, fs.names()
    out["worn_out"] = worn
    reasons = rec["end_reason"]
    out["landings_stopped"] = sum(r == "stopped" for r in reasons)
    out["landings_locked"] = sum(r == "locked" for r in reasons)
    out["landings_time_limit"] = sum(r == "time_limit" for r in reasons)
    # over the stopped landings only: a locked or time-limited landing has no stopping distance
    stopped = [d for d, r in zip(rec["stopping_distance_m"], reasons, strict=True) if r == "stopped"]
    out["mean_stopping_distance_m"] = float(np.mean(stopped)) if stopped else None
    if not worn:
        out["life_landings"] = None
        out["landings_flown"] = n
    return out
