"""``brake report benchmark DIR ...``: the headline table of finished ``brake benchmark`` runs.

One row per benchmark folder (its ``benchmark.json``): the mean stop and lock rates, distance,
time and brake and tire life used relative to the PID (IQM over seed x scenario), the mean
return, the probability of improvement over the PID on return, and the RUL-impact lives.
docs/results.md's benchmark table is this command's output, the README's headline table its
``--columns`` selection (tests/test_docs.py checks both).
"""

from __future__ import annotations

import numpy as np

from brake_env import cli
from brake_env.files import read_json_file

from ..common import markdown_table
from ..protocol import format_ci, wear_table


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
        try:
            doc = read_json_file(f"{f}/benchmark.json", "benchmark results")
            docs.append(doc)
            if args.by_wear and "by_wear" not in doc:
                raise ValueError("no per-wear results: rerun brake benchmark into it (it resumes, nothing is redone)")
            rows = [row(d) for d in docs] if not args.by_wear else None
        except (ValueError, KeyError) as exc:
            raise cli.UsageError(f"{f}: {exc}") from None
    print(wear_table(*docs) if args.by_wear else markdown_table(rows, columns))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
