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

from brake_env import ENV_IDS
from brake_env.params import select_scenarios
from brake_env.splits import family_of, get_split
from brake_env.wear import calibration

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


def _evaluate_batched(pol, scs, seed: int, profile: str, wear: float, split) -> list[dict[str, Any]]:
    """All scenarios at once in the batched vector env, the model predicting for all in one call.

    Sub-env i is bit for bit the single env reset with ``seed`` on scenario i; after its first
    landing ends, its later (autoreset) landings are ignored.
    """
    import gymnasium as gym

    gamma_f = float(calibration()["gamma_f"])
    n = len(scs)
    venv = gym.make_vec(
        ENV_IDS[pol.env],
        num_envs=n,
        vectorization_mode="vector_entry_point",
        scenario=[s.name for s in scs],
        profile=profile,
        **pol.env_kwargs,
    )
    obs, _ = venv.reset(seed=[seed] * n, options=_options(wear))
    records: list[dict[str, Any] | None] = [None] * n
    start = np.ones(n, dtype=bool)
    while any(r is None for r in records):
        obs, _, te, tr, info = venv.step(pol.act_batch(obs, start))
        start = te | tr
        for i in np.flatnonzero(te | tr):
            if records[i] is None:
                land = _row(info["landing"], i)
                records[i] = _record(scs[i], land, gamma_f, wear, _held(split, scs[i]))
    venv.close()
    return records  # type: ignore[return-value]


def _evaluate_lockstep(pol, scs, seed: int, profile: str, wear: float, split) -> list[dict[str, Any]]:
    """One single env per scenario (the policy's env: action-mode wrappers, the HUMS), stepped in
    lockstep so that the model predicts for all of them in one call; each env is exactly the one
    the sequential loop would reset with ``seed`` on that scenario."""
    gamma_f = float(calibration()["gamma_f"])
    envs = [pol.make_env() for _ in scs]
    obs = []
    for e, sc in zip(envs, scs, strict=True):
        o, _ = e.reset(seed=seed, options={"scenario": sc.name, "profile": profile, **(_options(wear) or {})})
        obs.append(o)
    live = list(range(len(scs)))
    records: list[dict[str, Any] | None] = [None] * len(scs)
    start = np.ones(len(scs), dtype=bool)
    o = np.stack(obs)
    while live:
        act = pol.act_batch(o, start)
        start = np.zeros(len(scs), dtype=bool)
        for i in list(live):
            o_i, _, te, tr, info = envs[i].step(act[i])
            o[i] = o_i
            if te or tr:
                records[i] = _record(scs[i], info["landing"], gamma_f, wear, _held(split, scs[i]))
                live.remove(i)
    for e in envs:
        e.close()
    return records  # type: ignore[return-value]


def _row(d: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env i's entry of a vector env's info dict (nested dicts included, ``_key`` masks dropped)."""
    return {k: _row(v, i) if isinstance(v, dict) else v[i] for k, v in d.items() if not k.startswith("_")}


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
    records: list[dict[str, Any]] = []
    if pol.act_batch is not None and pol.action_mode == "direct" and not pol.env_kwargs.get("health_obs"):
        for w in wear:
            records += _evaluate_batched(pol, scs, seed, profile, w, sp)
        return records, _summary(records, wear, pol)
    if pol.act_batch is not None:  # single envs (wrappers, the monitor) in lockstep: one predict for all
        for w in wear:
            records += _evaluate_lockstep(pol, scs, seed, profile, w, sp)
        return records, _summary(records, wear, pol)
    e = pol.make_env()
    gamma_f = float(calibration()["gamma_f"])
    it = [(w, sc) for w in wear for sc in scs]
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"brake eval {pol.name}", unit="landing", file=sys.stderr)
    for w, sc in it:
        obs, _ = e.reset(seed=seed, options={"scenario": sc.name, "profile": profile, **(_options(w) or {})})
        pol.reset()
        while True:
            obs, _, te, tr, info = e.step(pol(obs))
            if te or tr:
                break
        records.append(_record(sc, info["landing"], gamma_f, w, _held(sp, sc)))
    e.close()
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
