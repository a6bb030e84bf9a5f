"""The library of ``brake eval``: evaluate a policy on the test scenarios (the paper's 32), each landing on a
brake installed at a given point of its life (``--wear``, default a new brake).

Prints a markdown table and writes one record per scenario and wear (JSON, optionally CSV)
plus a summary: stopping distance and time (stopped landings only), slip RMSE and peak, time
above slip 0.3, wheel locks and low-speed locks, brake and tire energy and wear, and their
share of the brake's and the tire's life, the return and the safety cost (:mod:`brake_env.cost`:
``cost`` and its parts ``cost_lock``, ``cost_overrun``, ``cost_high_slip``). ``--env`` picks the
env version (``v1`` by default; an SB3 model runs on the version, action mode, history and
normalization its ``model.json`` records); ``--split`` marks the scenarios its training held out.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.params import select_scenarios
from brake_env.splits import family_of, get_split
from brake_env.wear import calibration

from .flights import Flight, fly
from .policies import Policy, as_policy, load_policy

COLUMNS = [
    ("scenario", "scenario", ""),
    ("stopped", "stopped", ""),
    ("locked", "locked", ""),
    ("stopping_distance_m", "distance [m]", ".1f"),
    ("stopping_time_s", "time [s]", ".2f"),
    ("slip_rmse", "slip RMSE", ".4f"),
    ("peak_slip", "peak slip", ".3f"),
    ("brake_energy_J", "energy [MJ]", ""),
    ("life_used_pct", "life used [%]", ".3f"),
    ("tire_life_used_pct", "tire life used [%]", ".3f"),
]


def _record(sc, s: dict[str, Any], gamma_f: float, wear: float = 0.0, held_out: bool | None = None) -> dict[str, Any]:
    return {
        "scenario": sc.name,
        "config": sc.config.name,
        "runway": sc.runway.name,
        "family": family_of(sc.runway.name),
        "wear_fraction": float(wear),
        "held_out": held_out,
        "stopped": bool(s["stopped"]),
        "locked": bool(s["locked"]),
        "end_reason": str(s["end_reason"]),
        "stopping_distance_m": float(s["stopping_distance_m"]),
        "stopping_time_s": float(s["stopping_time_s"]),
        "slip_rmse": float(s["slip_rmse"]),
        "peak_slip": float(s["peak_slip"]),
        "brake_energy_J": float(s["brake_energy_J"]),
        "tire_energy_J": float(s["tire_energy_J"]),
        "time_above_high_slip_s": float(s["time_above_high_slip_s"]),
        "wheel_stopped_s": float(s["wheel_stopped_s"]),
        "low_speed_lock": bool(s["low_speed_lock"]),
        "wear_gamma": float(s["wear_gamma"]),
        "life_used_pct": 100.0 * float(s["wear_gamma"]) / gamma_f,
        "tire_life_used_pct": 100.0 * float(s["tire_wear"]),
        "lock_event": bool(s["lock_event"]),
        "end_of_life": bool(s["end_of_life"]),
        "rul_true": float(s["rul_true"]),
        "overrun": bool(s["overrun"]),
        "return": float(s["return"]),
        **{f"reward_{k}": float(v) for k, v in s["reward_terms"].items()},
        "cost": float(s["cost"]),  # the safety cost (brake_env.cost): locks + overruns + s above slip 0.3
        **{f"cost_{k}": float(v) for k, v in s["cost_terms"].items()},
    }


def _options(wear: float) -> dict[str, Any] | None:
    return {"wear_fraction": wear} if wear > 0.0 else None


def _held(split, sc) -> bool | None:
    return None if split is None else split.is_held_out(sc)


def parse_wear(text: str) -> tuple[float, ...]:
    """``"0,0.5,0.9"`` -> (0.0, 0.5, 0.9); each in [0, 1)."""
    out = []
    for part in (p.strip() for p in str(text).split(",")):
        try:
            w = float(part)
        except ValueError:
            raise ValueError(
                f"--wear: {part!r} is not a number (fractions of the brake life, e.g. 0,0.5,0.9)"
            ) from None
        if not (0.0 <= w < 1.0):
            raise ValueError(f"--wear: {w} is outside [0, 1) (0 a new brake, 0.9 one with 10 % of its life left)")
        out.append(w)
    if not out:
        raise ValueError("--wear: give at least one fraction")
    return tuple(dict.fromkeys(out))


def evaluate(
    policy: str | Policy | Callable[[np.ndarray], Any] = "pid",
    scenarios: str = "all",
    seed: int = 0,
    algo: str | None = None,
    action_mode: str | None = None,
    profile: str = "nominal",
    progress: bool = False,
    vecnormalize: str | Path | None = None,
    env: str | None = None,
    wear: tuple[float, ...] = (0.0,),
    split: str | None = None,
) -> tuple[list[dict], dict]:
    """One landing per scenario and wear fraction, each on a brake reset with ``seed`` and
    installed at that point of its life (0: new); returns (records, summary).

    ``policy`` is a spec string (loaded with :func:`train.policies.load_policy`: ``pid``, an SB3 model,
    ``module:callable``, a TorchScript/ONNX file), a :class:`train.policies.Policy`, or a Python
    callable or object mapping an observation batch to actions (:func:`train.policies.as_policy`, the
    rule of :mod:`train.policies.external`); the records are those ``brake eval`` writes. An SB3 model runs
    in the action mode and with the normalization its metadata records
    (``algo``/``action_mode``/``vecnormalize`` only confirm it, or give it for a model without
    metadata). Batched policies (SB3 models, callables without a no-argument ``reset``) in the
    direct action mode run all scenarios in the batched vector env (one ``predict`` call per step for all of
    them) unless they observe the HUMS health (that needs the monitor on every landing); everything
    else runs the single env. ``env``: the env version (see
    :func:`train.policies.load_policy`); ``split``: a split name whose held-out scenarios the
    records flag (``held_out``).
    """
    scs = select_scenarios(scenarios)
    wear = tuple(wear)
    for w in wear:
        parse_wear(str(w))
    sp = None if split is None else get_split(split)
    if isinstance(policy, str):
        pol = load_policy(policy, algo, seed, action_mode, vecnormalize, env)
    else:
        if algo is not None or vecnormalize is not None:
            raise ValueError("algo and vecnormalize apply to a policy given by name (an SB3 model path)")
        pol = as_policy(policy, action_mode, env)
    gamma_f = float(calibration()["gamma_f"])
    progress_bar = None
    if progress and pol.act_batch is None:
        from tqdm import tqdm

        progress_bar = lambda it: tqdm(it, desc=f"brake eval {pol.name}", unit="landing", file=sys.stderr)  # noqa: E731
    records: list[dict[str, Any]] = []
    plan = [(w, sc) for w in wear for sc in scs]
    groups = [[(w, sc) for sc in scs] for w in wear] if pol.act_batch is not None else [plan]
    for group in groups:  # (a batched policy: one batch per wear, as the vector env takes one option set)
        flights = [Flight(seed, {"scenario": sc.name, "profile": profile, **(_options(w) or {})}) for w, sc in group]
        for (w, sc), land in zip(group, fly(pol, flights, progress_bar), strict=True):
            records.append(_record(sc, land, gamma_f, w, _held(sp, sc)))
    return records, _summary(records, wear, pol)


def _summary(records: list[dict], wear: tuple[float, ...], pol: Policy) -> dict[str, Any]:
    """:func:`summarize`, per wear too, and the env options of the policy's plant it was flown with
    (``plant_options``, where the model sets any: ``current_rise_rate``)."""
    from .envs import PLANT_OPTIONS

    out = summarize(records)
    if len(wear) > 1:
        out["by_wear"] = {str(w): summarize([r for r in records if r["wear_fraction"] == w]) for w in wear}
    plant = {k: pol.env_kwargs[k] for k in PLANT_OPTIONS if pol.env_kwargs.get(k) is not None}
    if plant:
        out["plant_options"] = plant
    return out


def summarize(records: list[dict]) -> dict[str, Any]:
    """Counts and means over the records.

    Stopping distance and time are averaged over the **stopped** landings only (a locked or
    time-limited landing has no stopping distance; they are counted in ``n_locked`` and
    ``n_time_limit``); ``landings_per_brake_equivalent`` is given only when every landing stopped.
    """
    if not records:
        raise ValueError("no landings to summarize")

    def mean(k, rs=records):
        return float(np.mean([r[k] for r in rs])) if rs else None

    stopped = [r for r in records if r["stopped"]]
    life = mean("life_used_pct")
    return {
        "n_scenarios": len(records),
        "n_stopped": len(stopped),
        "n_locked": sum(r["locked"] for r in records),
        "n_lock_events": sum(r.get("lock_event", r["locked"] or r["low_speed_lock"]) for r in records),
        "n_low_speed_lock": sum(r["low_speed_lock"] for r in records),
        "n_time_limit": sum(r["end_reason"] == "time_limit" for r in records),
        "n_overrun": sum(r["overrun"] for r in records),
        "mean_stopping_distance_m": mean("stopping_distance_m", stopped),
        "mean_stopping_time_s": mean("stopping_time_s", stopped),
        **{
            f"mean_{k}": mean(k)
            for k in (
                "slip_rmse",
                "peak_slip",
                "time_above_high_slip_s",
                "brake_energy_J",
                "tire_energy_J",
                "wear_gamma",
                "life_used_pct",
                "tire_life_used_pct",
                "return",
                "cost",
            )
            if all(k in r for r in records)
        },
        "landings_per_brake_equivalent": 100.0 / life if life and len(stopped) == len(records) else None,
    }


def summary_line(summary: dict[str, Any]) -> str:
    """The one-line summary brake eval prints under its table."""
    per_brake = summary["landings_per_brake_equivalent"]
    dist = summary["mean_stopping_distance_m"]
    return (
        f"stopped {summary['n_stopped']}/{summary['n_scenarios']}, locked {summary['n_locked']}, "
        f"wheel stopped before the aircraft {summary['n_low_speed_lock']}, time limit {summary['n_time_limit']}, "
        f"overrun {summary['n_overrun']}; mean distance of the stopped "
        + ("landings -" if dist is None else f"landings {dist:.1f} m")
        + f", mean slip RMSE {summary['mean_slip_rmse']:.4f}, mean life used per landing "
        f"{summary['mean_life_used_pct']:.3f} %" + (f" (= {per_brake:.0f} landings per brake)" if per_brake else "")
    )
