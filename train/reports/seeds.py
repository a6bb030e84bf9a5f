"""``brake report seeds MODEL.zip ...``: training seeds side by side on the test split.

Evaluates every model (and the PID) with ``brake eval``'s procedure on the 32 test scenarios at
each ``--wear`` (default a new, a mid-life and a worn brake) and prints one markdown row per
model and wear: landings stopped, locked and at the time limit, mean stopping distance and time
of the stopped landings, brake and tire life used per landing. A claim about a training
configuration needs several seeds: this table shows their spread, not an aggregate.
"""

from __future__ import annotations

import json
from pathlib import Path

from brake_env import cli

from ..evaluation import evaluate, parse_wear
from ..outputs import markdown_table

COLUMNS = [
    ("policy", "policy", ""),
    ("wear", "brake wear", ""),
    ("n_stopped", "stopped", "d"),
    ("n_locked", "locked", "d"),
    ("n_time_limit", "time limit", "d"),
    ("mean_stopping_distance_m", "mean distance of stopped [m]", ".1f"),
    ("mean_stopping_time_s", "mean time of stopped [s]", ".2f"),
    ("mean_peak_slip", "peak slip", ".3f"),
    ("mean_life_used_pct", "brake life/landing [%]", ".3f"),
    ("mean_tire_life_used_pct", "tire life/landing [%]", ".3f"),
]


def report_rows(models: list[str], wear: tuple[float, ...], seed: int = 0, env: str | None = None) -> list[dict]:
    rows = []
    for spec in ["pid", *models]:
        records, summary = evaluate(spec, "all", seed, env=env if spec == "pid" else None, wear=wear)
        per = summary.get("by_wear", {str(wear[0]): summary})
        name = "PID (reference)" if spec == "pid" else _name(spec)
        for w in wear:
            rows.append({"policy": name, "wear": f"{w:g}", **per[str(w)]})
    return rows


def _name(spec: str) -> str:
    meta_path = Path(spec).with_suffix(".json")
    if meta_path.exists():
        m = json.loads(meta_path.read_text())
        return f"{m.get('algo')} {m.get('action_mode')} seed {m.get('seed')}"
    return spec


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake report seeds", __doc__)
    ap.add_argument("models", nargs="+", help="SB3 model .zip files (brake train outputs)")
    ap.add_argument("--wear", default="0,0.5,0.9", help="brake life fractions (default 0,0.5,0.9)")
    ap.add_argument("--env", default="v1", help="env version of the PID row (default v1)")
    cli.add_seed(ap)
    return cli.run(ap, _main, argv)


def _main(args) -> int:
    try:
        rows = report_rows(args.models, parse_wear(args.wear), args.seed, args.env)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    print(markdown_table(rows, COLUMNS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
