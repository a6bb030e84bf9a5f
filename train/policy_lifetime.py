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
    action_mode: str = "direct",
    algo: str | None = None,
    max_landings: int = 1000,
    progress: bool = False,
    detector_params=None,
) -> dict[str, Any]:
    """One brake life under ``policy`` (see :func:`train.common.load_policy`; ``pid-env`` = the PID
    through the env); stops at end of life or after ``max_landings`` (``life_landings`` is then None).
    """
    from monitor import HUMSPipeline
    from monitor.observer import bench_mu_b_mean
    from monitor.wrappers import HUMSWrapper

    from .common import load_policy, make_env
    from .lifetime import PROFILES, lifetime_metrics

    if profile not in PROFILES:
        raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
    if max_landings < 1:
        raise ValueError("max_landings must be >= 1")
    act, reset_policy = load_policy("pid" if policy == "pid-env" else policy, algo, seed)
    pipe = HUMSPipeline(detector_params=detector_params)
    env = HUMSWrapper(make_env(action_mode, profile=profile), pipeline=pipe)
    camp = env.unwrapped.campaign
    kb = camp.model.brake.torque_gain
    keys = (
        "rul_true",
        "rul_est",
        "z",
        "mu_b_true",
        "mu_b_est",
        "c_e_est",
        "c_e_true",
        "component",
        "flag",
        "tested",
        "scenario",
        "stopping_distance_m",
        "end_reason",
    )
    rec: dict[str, list] = {k: [] for k in keys}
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
        s, h = info["landing"], info["hums"]
        rec["rul_true"].append(s["rul_true"])
        rec["rul_est"].append(h["rul"])
        rec["z"].append(h["z"])
        rec["mu_b_true"].append(bench_mu_b_mean(np.array(torque), np.array(p_meas), kb, pipe.observer.params))
        rec["mu_b_est"].append(h["mu_b"])
        rec["c_e_est"].append(h["c_e"])
        rec["c_e_true"].append(s["cumulative_energy_J"])
        rec["component"].append(h["component"])
        rec["flag"].append(h["flag"])
        rec["tested"].append(h["tested"])
        rec["scenario"].append(s["scenario"])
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
    flags = [i + 1 for i, f in enumerate(rec["flag"]) if f]
    det = pipe.detector
    out: dict[str, Any] = {
        "policy": policy,
        "action_mode": action_mode,
        "profile": profile,
        "seed": int(seed),
        "life_landings": n,
        "worn_out": worn,
        "onset_landing": camp.degradation.onset_landing,
        "window_n": int(det.window_),
        "alpha": det.params.alpha,
        "alternative": det.params.alternative,
        "z_critical": det.z_critical,
        "flags": flags,
        "first_flag": flags[0] if flags else None,
        "elapsed_s": time.perf_counter() - t0,
    }
    out.update(rec)
    out.update(lifetime_metrics(out))
    reasons = rec["end_reason"]
    out["landings_stopped"] = sum(r == "stopped" for r in reasons)
    out["landings_locked"] = sum(r == "locked" for r in reasons)
    out["landings_time_limit"] = sum(r == "time_limit" for r in reasons)
    out["mean_stopping_distance_m"] = float(np.mean(rec["stopping_distance_m"]))
    if not worn:
        out["life_landings"] = None
        out["landings_flown"] = n
    return out
