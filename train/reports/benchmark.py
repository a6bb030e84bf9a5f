"""``brake report benchmark DIR ...``: the headline table of finished ``brake benchmark`` runs.

One row per benchmark folder (its ``benchmark.json``): the mean stop and lock rates, distance,
time and brake and tire life used relative to the PID (IQM over seed x scenario), the mean
return, the probability of improvement over the PID on return, and the RUL-impact lives.
docs/results.md's benchmark table is this command's output, the README's headline table its
``--columns`` selection (tests/test_docs.py checks both).

Every ``benchmark.json`` is checked as it is read (:func:`read_benchmark`, :func:`check_benchmark`):
the document :mod:`train.protocol` writes, its types, required keys and ranges (rates and
probabilities in [0, 1], distances, times, wear used and ratios to the PID finite and >= 0, counts
integers >= 0, a non-empty list of seeds, ...). ``null`` is allowed where the protocol writes it: an
undefined statistic (the distance of a run that never stopped, a ratio to nothing, every statistic of
an aggregate over no scenario). A file that does not fit is a one-line error naming the file and the
field, exit code 2.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli
from brake_env.files import Field, read_json_file, wanted

from ..outputs import markdown_table
from ..protocol import LIFE_SCHEMA, METRICS, RELATIVE, SELECT, STOPPED_ONLY, WEAR_METRICS, format_ci, wear_table

# ---- what a benchmark.json must be (train.protocol._run_benchmark writes it) -------------------

_STATS = ("iqm", "ci_low", "ci_high", "mean", "mean_ci_low", "mean_ci_high")
"""The statistics of an aggregate (:func:`train.protocol.iqm_ci`), with its ``n_tasks``."""
_VS_PID = tuple(f"{n}_vs_pid" for n in RELATIVE)
_WEAR_VS_PID = tuple(f"{n}_vs_pid" for n in ("stopping_distance_m", "brake_life_used_pct", "tire_life_used_pct"))
_UNDEFINABLE = (*STOPPED_ONLY, *_VS_PID)
"""Metrics whose statistics may be undefined (null) on their own: no landing stopped, a ratio to 0."""


def _range(metric: str) -> tuple[float | None, float | None]:
    """The bounds of a metric: a rate in [0, 1], the return any number, the rest (distances, times,
    life used, ratios to the PID) >= 0."""
    if metric.endswith("_rate"):
        return 0, 1
    return (None, None) if metric == "return" else (0, None)


def _metric_fields(nullable: bool) -> dict[str, Field]:
    """A per-seed or per-family row's metrics (``nullable``: any of them may be undefined)."""
    return {n: Field("number", nullable=nullable or n in STOPPED_ONLY, low=_range(n)[0], high=_range(n)[1])
            for n in METRICS}  # fmt: skip


PER_SEED_SCHEMA = {
    "seed": Field("int", low=0),
    "policy": Field("str"),
    "sha256": Field("str", required=False),
    "landings": Field("int", low=0),
    **_metric_fields(False),
    "validated": Field("bool", required=False),
    "usable_after_steps": Field("int", required=False, nullable=True, low=0),
    "usable_after_s": Field("number", required=False, nullable=True, low=0),
}
"""A ``per_seed`` row of ``benchmark.json`` (the time-to-usable fields: seeds trained with validation)."""
FAMILY_SCHEMA = {"family": Field("str"), **_metric_fields(True)}
"""A ``families`` row (a family no test scenario flew has undefined metrics)."""
BENCHMARK_SCHEMA = {
    "agent": Field("str"),
    "seeds": Field("list"),
    "episodes": Field("int", low=1),
    "wear": Field("list"),
    "eval_seeds": Field("dict"),
    "scenarios": Field("list"),
    "aggregate": Field("dict"),
    "pid_aggregate": Field("dict"),
    "probability_of_improvement_over_pid": Field("dict"),
    "per_seed": Field("list", required=False, items=PER_SEED_SCHEMA),
    "families": Field("list", items=FAMILY_SCHEMA),
    "by_wear": Field("dict", required=False),
    "seeds_all_stopped_no_lock": Field("list", required=False),
    "selected": Field("str", required=False, nullable=True, choices=SELECT),
    "lifetimes": Field("list", required=False, items=LIFE_SCHEMA),
    "models": Field("dict", required=False),
    "wall_s": Field("number", required=False, low=0),
    "wall_s_total": Field("number", required=False, low=0),
}
"""The top level of ``benchmark.json`` (the aggregates' insides: :func:`check_benchmark`)."""
_PI_SCHEMA = {k: Field("number", nullable=True, low=0, high=1) for k in ("p", "ci_low", "ci_high")}


def _shown(v: Any) -> str:
    return json.dumps(v)[:60]


def _wanted(f: Field) -> str:
    return f"{wanted(f)}{' or null' if f.nullable else ''}"


def _value_problem(where: str, v: Any, f: Field) -> str | None:
    """Why ``v`` (at ``where``) does not fit ``f``, or None (numbers must also be finite)."""
    if v is None:
        return None if f.nullable else f"{where} must be {_wanted(f)}, got null"
    ok = {
        "int": isinstance(v, int) and not isinstance(v, bool),
        "number": isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v),
        "str": isinstance(v, str),
        "bool": isinstance(v, bool),
        "list": isinstance(v, list),
        "dict": isinstance(v, dict),
    }[f.kind]
    if not ok or (f.low is not None and v < f.low) or (f.high is not None and v > f.high):
        return f"{where} must be {_wanted(f)}, got {_shown(v)}"
    if f.choices is not None and v not in f.choices:
        return f"{where} must be one of {list(f.choices)}, got {_shown(v)}"
    if f.items is not None:
        for j, item in enumerate(v):
            why = _object_problem(f"{where}[{j}]", item, f.items)
            if why is not None:
                return why
    return None


def _object_problem(where: str, obj: Any, schema: Mapping[str, Field]) -> str | None:
    """Why ``obj`` (at ``where``, ``""``: the document) is not an object fitting ``schema``, or None."""
    if not isinstance(obj, dict):
        return f"{where or 'the document'} must be a JSON object, got {_shown(obj)}"
    for name, f in schema.items():
        at = f"{where}.{name}" if where else name
        if name not in obj:
            if f.required:
                return f"{at} is missing"
            continue
        why = _value_problem(at, obj[name], f)
        if why is not None:
            return why
    return None


def _list_problem(where: str, v: list, item: Field, nonempty: bool = True, unique: bool = False) -> str | None:
    if nonempty and not v:
        return f"{where} must be a non-empty list, got []"
    for j, x in enumerate(v):
        why = _value_problem(f"{where}[{j}]", x, item)
        if why is not None:
            return why
        if unique and x in v[:j]:
            return f"{where}[{j}]: {_shown(x)} is listed twice"
    return None


def _aggregates_problem(where: str, agg: dict, required: tuple[str, ...]) -> str | None:
    """Why ``agg`` (metric name -> :func:`train.protocol.iqm_ci` statistics) is not an aggregate of
    the ``required`` metrics and maybe others, or None. A statistic may be null where it can be
    undefined: a metric of :data:`_UNDEFINABLE`, or any metric over no scenario (``n_tasks`` 0)."""
    for name in required:
        if name not in agg:
            return f"{where}.{name} is missing"
    for name, v in agg.items():
        at = f"{where}.{name}"
        why = _object_problem(at, v, {"n_tasks": Field("int", low=0)})
        if why is not None:
            return why
        lo, hi = _range(name)
        nullable = name in _UNDEFINABLE or v["n_tasks"] == 0
        why = _object_problem(at, v, {s: Field("number", nullable=nullable, low=lo, high=hi) for s in _STATS})
        if why is not None:
            return why
        for a, b in (("ci_low", "ci_high"), ("mean_ci_low", "mean_ci_high")):
            if v[a] is not None and v[b] is not None and v[a] > v[b]:
                return f"{at}.{a} ({_shown(v[a])}) must not be above {at}.{b} ({_shown(v[b])})"
    return None


def _non_finite(x: Any, where: str) -> str | None:
    """The first NaN or infinity (JSON's ``NaN``/``Infinity``) anywhere in ``x``, as a problem."""
    if isinstance(x, float) and not math.isfinite(x):
        return f"{where or 'the document'} must be a finite number, got {_shown(x)}"
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, list) else ()
    for k, v in items:
        why = _non_finite(v, f"{where}[{k}]" if isinstance(x, list) else f"{where}.{k}" if where else str(k))
        if why is not None:
            return why
    return None


def check_benchmark(doc: Any) -> str | None:
    """Why ``doc`` (a parsed ``benchmark.json``) is not a benchmark document that
    :func:`train.protocol.run_benchmark` could have written, naming the field
    (``aggregate.stop_rate.mean must be a number in [0, 1], got -1``), or None if it is one.

    Checked: the top level (:data:`BENCHMARK_SCHEMA`: types, required keys, the ``per_seed``,
    ``families`` and ``lifetimes`` rows); the seeds (a non-empty list of distinct integers >= 0) and
    wears (fractions in [0, 1]); every aggregate (``aggregate``, ``pid_aggregate``, each ``by_wear``
    entry: the metrics it must hold, each statistic a finite number in the metric's range, or null
    where it can be undefined); the probabilities of improvement (in [0, 1], or null); the clean
    seeds (seeds of the run); and no NaN or infinity anywhere."""
    why = _object_problem("", doc, BENCHMARK_SCHEMA)
    if why is not None:
        return why
    if not doc["agent"]:
        return 'agent must be a non-empty string, got ""'
    why = (
        _list_problem("seeds", doc["seeds"], Field("int", low=0), unique=True)
        or _list_problem("wear", doc["wear"], Field("number", low=0, high=1), unique=True)
        or _list_problem("scenarios", doc["scenarios"], Field("str"), nonempty=False)
        or _aggregates_problem("aggregate", doc["aggregate"], (*METRICS, *_VS_PID))
        or _aggregates_problem("pid_aggregate", doc["pid_aggregate"], tuple(METRICS))
    )
    if why is not None:
        return why
    for w, agg in (doc.get("by_wear") or {}).items():
        try:
            known = float(w) in doc["wear"]
        except ValueError:
            known = False
        if not known:
            return f"by_wear.{w}: {w!r} is not one of the wear fractions {doc['wear']}"
        why = _object_problem(f"by_wear.{w}", agg, {}) or _aggregates_problem(
            f"by_wear.{w}", agg, (*WEAR_METRICS, *_WEAR_VS_PID)
        )
        if why is not None:
            return why
    for k, pi in doc["probability_of_improvement_over_pid"].items():
        why = _object_problem(f"probability_of_improvement_over_pid.{k}", pi, _PI_SCHEMA)
        if why is not None:
            return why
    for j, p in enumerate(doc.get("per_seed") or []):
        if p.get("usable_after_steps") is not None and p.get("usable_after_s") is None:
            return f"per_seed[{j}].usable_after_s must be a number >= 0 where usable_after_steps is, got null"
    clean = doc.get("seeds_all_stopped_no_lock")
    if clean is not None:
        why = _list_problem("seeds_all_stopped_no_lock", clean, Field("int", low=0), nonempty=False, unique=True)
        if why is not None:
            return why
        for j, s in enumerate(clean):
            if s not in doc["seeds"]:
                return f"seeds_all_stopped_no_lock[{j}] must be one of seeds {doc['seeds']}, got {_shown(s)}"
    return _non_finite(doc, "")


def read_benchmark(path: str | Path) -> dict:
    """The checked benchmark document in ``path`` (a ``benchmark.json``): a ``ValueError`` naming the
    file says why it cannot be read or is not one (:func:`check_benchmark`)."""
    doc = read_json_file(path, "benchmark results")
    why = check_benchmark(doc)
    if why is not None:
        raise ValueError(f"{path}: {why}")
    return doc


def _ci(v: dict | None, which: str = "iqm", fmt: str = ".3f") -> str:
    return format_ci(v, which, fmt)  # three decimals in the headline table


def _mean(life: list[dict], key: str, fmt: str) -> str:
    """The mean of ``key`` over the lives (``-`` for none, or an undefined mean)."""
    vals = [x[key] for x in life if x.get(key) is not None]
    return cli.format_number(float(np.mean(vals)), fmt) if vals else cli.UNDEFINED


def _usable(per_seed: list[dict]) -> str:
    """The time to a usable anti-skid over the validated seeds: the median training steps and
    seconds of those that became usable, and how many did (``-``: no seed was validated)."""
    val = [p for p in per_seed if p.get("validated")]
    if not val:
        return cli.UNDEFINED
    ok = [p for p in val if p.get("usable_after_steps") is not None]
    if not ok:
        return f"never (0 of {len(val)})"
    steps = float(np.median([p["usable_after_steps"] for p in ok]))
    secs = float(np.median([p["usable_after_s"] for p in ok]))
    return f"{steps:,.0f} steps, {cli.format_number(secs, '.0f')} s ({len(ok)} of {len(val)})"


def row(doc: dict) -> dict:
    a = doc["aggregate"]
    life = doc.get("lifetimes") or []
    pi = doc["probability_of_improvement_over_pid"].get("return")
    rel = {n: a.get(f"{n}_vs_pid", {"iqm": 1.0, "ci_low": 1.0, "ci_high": 1.0}) for n in
           ("stopping_distance_m", "brake_life_used_pct", "tire_life_used_pct")}  # fmt: skip
    return {
        "agent": doc["agent"],
        "runs": f"{len(doc['seeds'])} x {doc['episodes']} x {len(doc['wear'])}",
        "stop": _ci(a["stop_rate"], "mean"),
        "lock": _ci(a["lock_rate"], "mean"),
        "dist": _ci(rel["stopping_distance_m"], fmt=".2f"),
        "brake": _ci(rel["brake_life_used_pct"], fmt=".2f"),
        "tire": _ci(rel["tire_life_used_pct"], fmt=".2f"),
        "ret": _ci(a["return"], "mean"),
        "pi": "-" if pi is None else format_ci({**pi, "iqm": pi["p"]}, "iqm", ".2f"),
        "life": _mean(life, "landings", ".0f"),
        "tires": _mean(life, "tire_replacements", ".1f"),
        "locks": _mean(life, "lock_events", ".0f"),
        "alarms": f"{sum(x['false_alarms'] for x in life)}" if life else "-",
        "usable": _usable(doc.get("per_seed") or []),
        "clean": "-" if "seeds_all_stopped_no_lock" not in doc else
                 f"{len(doc['seeds_all_stopped_no_lock'])} of {len(doc['seeds'])}",
    }  # fmt: skip


COLUMNS = [
    ("agent", "agent", ""),
    ("runs", "seeds x episodes x wears", ""),
    ("stop", "stop rate", ""),
    ("lock", "lock rate", ""),
    ("clean", "seeds with 0 locks, all stopped", ""),
    ("usable", "time to usable (validation)", ""),
    ("dist", "distance / PID (IQM)", ""),
    ("brake", "brake wear / PID", ""),
    ("tire", "tire wear / PID", ""),
    ("ret", "mean return", ""),
    ("pi", "P(return > PID)", ""),
    ("life", "brake life [landings]", ""),
    ("tires", "tires per brake", ""),
    ("locks", "lock events per life", ""),
    ("alarms", "false alarms", ""),
]


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake report benchmark", __doc__)
    ap.add_argument("folders", nargs="+", help="brake benchmark output folders")
    ap.add_argument(
        "--by-wear", action="store_true", help="one row per agent and evaluation brake wear (new, mid-life, worn)"
    )
    ap.add_argument(
        "--columns",
        help="comma-separated columns of the per-agent table, in this order (default: all), of: "
        + ", ".join(f"{k} ({h})" for k, h, _ in COLUMNS),
    )
    return cli.run(ap, _main, argv)


def _columns(spec: str | None) -> list[tuple[str, str, str]]:
    """The table's columns named by ``--columns`` (all of them when it is not given)."""
    if spec is None:
        return COLUMNS
    by_key = {c[0]: c for c in COLUMNS}
    keys = [k.strip() for k in spec.split(",")]
    bad = [k for k in keys if k not in by_key]
    if bad:
        raise cli.UsageError(f"--columns: unknown column {bad[0]!r}; choose from {', '.join(by_key)}")
    if len(set(keys)) != len(keys):
        raise cli.UsageError(f"--columns: a column is named twice in {spec!r}")
    return [by_key[k] for k in keys]


def _main(args) -> int:
    if args.by_wear and args.columns is not None:
        raise cli.UsageError("--columns: the --by-wear table has fixed columns; give one or the other")
    columns = _columns(args.columns)
    docs = []
    for f in args.folders:
        path = Path(f) / "benchmark.json"
        try:
            doc = read_benchmark(path)  # (a ValueError naming the file and the field)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        if args.by_wear and "by_wear" not in doc:
            raise cli.UsageError(
                f"{path}: no per-wear results: rerun brake benchmark into {f} (it resumes, nothing is redone)"
            )
        docs.append(doc)
    rows = [row(d) for d in docs] if not args.by_wear else None
    print(wear_table(*docs) if args.by_wear else markdown_table(rows, columns))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
