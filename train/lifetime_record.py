"""The per-landing record of a brake life with the HUMS, shared by the PID and any-policy lifetimes."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

PROFILES = ("nominal", "faulty")

RECORD_KEYS = (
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
    "tire_wear",
    "tire_wear_cumulative",
    "lock_event",
)
"""Per-landing lists of a lifetime record (index i = landing i + 1)."""


def new_record() -> dict[str, list]:
    return {k: [] for k in RECORD_KEYS}


def append_landing(rec: dict[str, list], summary: dict[str, Any], hums: dict[str, Any], mu_b_true: float) -> None:
    """One landing into the record: the env's landing summary and the HUMS report (as a dict)."""
    rec["rul_true"].append(summary["rul_true"])
    rec["rul_est"].append(hums["rul"])
    rec["z"].append(hums["z"])
    rec["mu_b_true"].append(mu_b_true)
    rec["mu_b_est"].append(hums["mu_b"])
    rec["c_e_est"].append(hums["c_e"])
    rec["c_e_true"].append(summary["cumulative_energy_J"])
    rec["component"].append(hums["component"])
    rec["flag"].append(hums["flag"])
    rec["tested"].append(hums["tested"])
    rec["scenario"].append(summary["scenario"])
    rec["tire_wear"].append(summary["tire_wear"])
    rec["tire_wear_cumulative"].append(summary["tire_wear_cumulative"])
    rec["lock_event"].append(bool(summary["lock_event"]))


def fault_onset(profile: str, faults) -> int | None:
    """The landing after which a life is faulty (``onset_landing`` of the record: flags up to it
    are false alarms), from the profile or the earliest fault; None for a healthy life."""
    from brake_env.faults import parse_faults
    from brake_env.wear import profile as get_profile

    fs = parse_faults(faults)
    if fs:
        return min(f.onset_landing for f in fs.faults) - 1
    return get_profile(profile).onset_landing


def finish_record(rec: dict[str, list], profile: str, seed: int, onset: int | None, det, t0: float) -> dict[str, Any]:
    """The lifetime record: header (profile, seed, detector settings, flags), lists, metrics."""
    flags = [i + 1 for i, f in enumerate(rec["flag"]) if f]
    out = {
        "profile": profile,
        "seed": int(seed),
        "life_landings": len(rec["flag"]),
        "onset_landing": onset,
        "window_n": int(det.window_),
        "alpha": det.params.alpha,
        "alternative": det.params.alternative,
        "z_critical": det.z_critical,
        "flags": flags,
        "first_flag": flags[0] if flags else None,
        # the tire: landings ending on a worn-out tread (each tire is changed before the next landing)
        "tire_replacements": sum(1 for w in rec["tire_wear_cumulative"] if w >= 1.0),
        "tires_used": sum(rec["tire_wear"]),
        "lock_events": sum(rec["lock_event"]),
        "elapsed_s": time.perf_counter() - t0,
    }
    out.update(rec)
    out.update(lifetime_metrics(out))
    return out


def lifetime_metrics(r: dict[str, Any]) -> dict[str, Any]:
    """Statistics of one life: false alarms, detection delay, missed windows, RUL and mu_b errors."""
    onset = r["onset_landing"]
    flags = r["flags"]
    first = r["first_flag"]
    n = r["life_landings"]
    rt, re_ = np.asarray(r["rul_true"]), np.asarray(r["rul_est"])
    mt, me = np.asarray(r["mu_b_true"], float), np.asarray(r["mu_b_est"], float)
    ok = np.isfinite(mt) & np.isfinite(me) & np.asarray(r.get("tested", [True] * n), bool)
    tested = [i + 1 for i, z in enumerate(r["z"]) if z is not None and np.isfinite(z)]
    m: dict[str, Any] = {
        "false_alarms": len(flags) if onset is None else sum(1 for f in flags if f <= onset),
        "detection_delay": None if (onset is None or first is None or first <= onset) else first - onset,
        "missed_after_first_flag": 0 if first is None else sum(1 for k in tested if k > first and k not in set(flags)),
        "rul_err_max": float(np.max(np.abs(re_ - rt))) if n else float("nan"),
        "rul_err_rms": float(np.sqrt(np.mean((re_ - rt) ** 2))) if n else float("nan"),
        "mu_b_err_max": float(np.max(np.abs(me[ok] - mt[ok]))) if ok.any() else float("nan"),
        "mu_b_err_rms": float(np.sqrt(np.mean((me[ok] - mt[ok]) ** 2))) if ok.any() else float("nan"),
    }
    z = np.array([np.nan if v is None else v for v in r["z"]], float)
    healthy = z[: min(onset, n)] if onset is not None else z
    m["max_abs_z_healthy"] = float(np.nanmax(np.abs(healthy))) if np.isfinite(healthy).any() else float("nan")
    if onset is not None:
        pre = slice(0, min(onset, n))
        m["rul_err_max_before_onset"] = float(np.max(np.abs(re_[pre] - rt[pre])))
        after = z[first:] if first is not None else z[:0]
        m["min_abs_z_after_first_flag"] = float(np.nanmin(np.abs(after))) if np.isfinite(after).any() else None
    return m
