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
    "rul_archard",
    "rul_low",
    "rul_high",
    "wear_rate",
    "rul_landings",
    "rul_landings_low",
    "rul_landings_high",
    "sensor_fault",
    "suspected",
    "valid",
    "hypothesis",
    "hypothesis_prob",
    "mu_x",
    "cusum",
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
    for k in (
        "rul_archard",
        "rul_low",
        "rul_high",
        "wear_rate",
        "rul_landings",
        "rul_landings_low",
        "rul_landings_high",
    ):
        rec[k].append(hums.get(k, hums["rul"] if k.startswith("rul") and "landings" not in k else float("nan")))
    rec["sensor_fault"].append(bool(hums.get("sensor_fault", False)))
    rec["valid"].append(bool(hums.get("valid", True)))
    rec["suspected"].append(",".join(hums.get("suspected", [])))
    rec["hypothesis"].append(hums.get("hypothesis", ""))
    rec["hypothesis_prob"].append(hums.get("hypothesis_prob", float("nan")))
    rec["mu_x"].append(hums.get("mu_x", float("nan")))
    rec["cusum"].append(hums.get("cusum", float("nan")))


def fault_onset(profile: str, faults) -> int | None:
    """The first faulty landing of a life (1-based: ``onset_landing`` of the record; flags before it
    are false alarms), from the earliest fault or the profile (whose own ``onset_landing`` is the
    last healthy landing); None for a healthy life."""
    from brake_env.faults import parse_faults
    from brake_env.wear import profile as get_profile

    fs = parse_faults(faults)
    if fs:
        return min(f.onset_landing for f in fs.faults)
    onset = get_profile(profile).onset_landing
    return None if onset is None else onset + 1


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
        "false_alarms": len(flags) if onset is None else sum(1 for f in flags if f < onset),
        # landings from the onset to the first flag (0: flagged on the onset landing itself)
        "detection_delay": None if (onset is None or first is None or first < onset) else first - onset,
        "missed_after_first_flag": 0 if first is None else sum(1 for k in tested if k > first and k not in set(flags)),
        "rul_err_max": float(np.max(np.abs(re_ - rt))) if n else float("nan"),
        "rul_err_rms": float(np.sqrt(np.mean((re_ - rt) ** 2))) if n else float("nan"),
        "mu_b_err_max": float(np.max(np.abs(me[ok] - mt[ok]))) if ok.any() else float("nan"),
        "mu_b_err_rms": float(np.sqrt(np.mean((me[ok] - mt[ok]) ** 2))) if ok.any() else float("nan"),
    }
    m.update(prognostics_summary(r))
    z = np.array([np.nan if v is None else v for v in r["z"]], float)
    healthy = z[: min(onset - 1, n)] if onset is not None else z
    m["max_abs_z_healthy"] = float(np.nanmax(np.abs(healthy))) if np.isfinite(healthy).any() else float("nan")
    if onset is not None:
        pre = slice(0, min(onset - 1, n))
        # (a fault from the first landing leaves no landing before its onset)
        m["rul_err_max_before_onset"] = float(np.max(np.abs(re_[pre] - rt[pre]))) if min(onset - 1, n) else float("nan")
        after = z[first:] if first is not None else z[:0]
        m["min_abs_z_after_first_flag"] = float(np.nanmin(np.abs(after))) if np.isfinite(after).any() else None
    return m


def prognostics_summary(r: dict[str, Any]) -> dict[str, Any]:
    """The health-state estimator's record over a life: the RUL error from 10 landings after the
    first brake flag to the end of life and the 90 % interval's coverage of the true RUL over the
    same landings, ProgPy's alpha-lambda (alpha 0.2, beta 0.5), prognostic horizon and cumulative
    relative accuracy of the RUL in landings from the first flag
    (:func:`monitor.prognostics.prognostics_metrics`), and the sensor-fault landings (None where
    undefined)."""
    from monitor.prognostics import prognostics_metrics

    n = r["life_landings"]
    first = r["first_flag"]
    out: dict[str, Any] = {
        "sensor_fault_landings": [i + 1 for i, f in enumerate(r.get("sensor_fault", [])) if f],
        "rul_err_max_after_detection": None,
        "rul_interval_coverage": None,
        "alpha_lambda": None,
        "prognostic_horizon": None,
        "relative_accuracy": None,
    }
    if first is None or not n or "rul_low" not in r or len(r["rul_low"]) != n:
        return out
    rt, re_ = np.asarray(r["rul_true"], float), np.asarray(r["rul_est"], float)
    lo, hi = np.asarray(r["rul_low"], float), np.asarray(r["rul_high"], float)
    k = first - 1
    if k + 9 < n:
        out["rul_err_max_after_detection"] = float(np.max(np.abs(re_[k + 9 :] - rt[k + 9 :])))
        c = slice(k + 9, n)  # (from 10 landings after the flag on, as the error)
        out["rul_interval_coverage"] = float(np.mean((lo[c] <= rt[c] + 1e-12) & (rt[c] <= hi[c] + 1e-12)))
    worn = bool(rt[-1] <= 0.0)
    if worn:  # the true RUL in landings is known only for a life flown to its end
        out.update(prognostics_metrics(r["rul_landings"], r["rul_landings_low"], r["rul_landings_high"], k))
    return out
