"""Regenerate the documentation's figures from their captions, and the data they plot.

    python tools/regen_figures.py [--check]

Every figure of the README and docs/ whose caption names a ``brake ...`` command writing a PNG
under ``docs/`` (``brake render --out docs/X.png``, ``brake life one ... --plot docs/X.png``) is
redrawn by running that command from the repository root (in this process; a ``--json FILE`` of
the caption goes to a temporary folder instead). ``docs/figures.json`` then holds, per figure,
the command and the numbers it plots (life length, onset, first flag, the RUL and Z series'
summaries; a landing's end and stopping distance). ``tests/test_figures.py`` runs each command's
data path again and compares it with that file, so a figure whose data has changed fails loudly:
rerun this tool and commit the PNGs with ``docs/figures.json``. ``--check`` only compares (exit 1
on a difference) and draws nothing. A few seconds per figure.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import re
import shlex
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "figures.json"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

CAPTION = re.compile(r"brake (?:render|life one)\b[^`\n|]*?--(?:out|plot) (docs/[\w.-]+\.png)[^`\n|]*")
"""A caption's command: ``brake render``/``brake life one`` writing a PNG under docs/ (to the end of
its code span, table cell or line)."""

DIGITS = 4
"""Floats are stored rounded to this many decimals (below 0.01: to 2 significant digits; the stopping
distance: 0.1 m, as the command prints it); the test allows one unit of the last digit."""


def caption_commands() -> dict[str, list[str]]:
    """Every figure under docs/ that a caption of the README or docs/ draws with a ``brake`` command:
    ``{"docs/X.png": [command, ...]}`` (each distinct command once, in the order of the docs)."""
    out: dict[str, list[str]] = {}
    for doc in DOCS:
        for m in CAPTION.finditer(doc.read_text()):
            cmd = " ".join(m.group(0).split())
            if cmd not in out.setdefault(m.group(1), []):
                out[m.group(1)].append(cmd)
    return out


def _without(args: list[str], option: str) -> list[str]:
    """``args`` without ``option`` and its value."""
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
        elif a == option:
            skip = True
        elif not a.startswith(option + "="):
            out.append(a)
    return out


def _same_figure(command: str) -> tuple[str, ...]:
    """A command's arguments that decide its figure (``--json``, ``--no-progress`` decide nothing)."""
    return tuple(_without(shlex.split(command), "--json"))


def _r(x):
    """``x`` rounded to :data:`DIGITS` decimals, or to 2 significant digits below 0.01 (an error of
    2.7e-05 is not 0.0)."""
    if x is None:
        return None
    x = float(x)
    return round(x, DIGITS) if abs(x) >= 0.01 else float(f"{x:.2g}")


def _life_summary(r: dict) -> dict:
    """What ``brake life one --plot`` draws from a life record (``train.lives.lifetime_figure``)."""
    z = [v for v in r["z"] if v is not None]
    return {
        "profile": r["profile"],
        "seed": r["seed"],
        "life_landings": r["life_landings"],
        "onset_landing": r["onset_landing"],
        "first_flag": r["first_flag"],
        "flagged_landings": int(sum(bool(f) for f in r["flag"])),
        "false_alarms": r["false_alarms"],
        "window_n": r["window_n"],
        "z_critical": _r(r["z_critical"]),
        "series_length": {k: len(r[k]) for k in ("rul_true", "rul_est", "z", "flag")},
        "untested_landings": len(r["z"]) - len(z),
        "rul_true": {"first": _r(r["rul_true"][0]), "last": _r(r["rul_true"][-1])},
        "rul_est": {"min": _r(min(r["rul_est"])), "max": _r(max(r["rul_est"])), "last": _r(r["rul_est"][-1])},
        "z": {"min": _r(min(z)), "max": _r(max(z))},
        "rul_err_max": _r(r["rul_err_max"]),
        "rul_err_rms": _r(r["rul_err_rms"]),
        "max_abs_z_healthy": _r(r["max_abs_z_healthy"]),
    }


PRINTED = re.compile(r"^(?P<out>.+): (?P<scenario>\S+) under (?P<policy>.+), (?P<end>[\w ]+), (?P<d>[-\d.]+) m$")
"""``brake render``'s last line: ``OUT: SCENARIO under POLICY, END_REASON, D m``."""


def figure_data(command: str, workdir: Path, draw: bool = False) -> dict:
    """Run a caption's ``command`` in this process and return the numbers its figure plots. With
    ``draw`` the PNG is written where the command says (run from the repository root); without it
    ``brake life one`` draws nothing and ``brake render`` draws into ``workdir``. A ``--json`` goes to
    ``workdir``."""
    from train.cli import main

    args = shlex.split(command)
    assert args[0] == "brake", command
    args = args[1:]
    out = io.StringIO()
    if args[:2] == ["life", "one"]:
        args = _without(args, "--json")
        if not draw:
            args = _without(args, "--plot")
        record = workdir / "life.json"
        with contextlib.redirect_stdout(out):
            rc = main([*args, "--json", str(record), "--no-progress"])
        assert rc == 0, (command, out.getvalue())
        return _life_summary(json.loads(record.read_text()))
    if args[:1] == ["render"]:
        if not draw:
            args = [*_without(args, "--out"), "--out", str(workdir / "render.png")]
        with contextlib.redirect_stdout(out):
            rc = main(args)
        assert rc == 0, (command, out.getvalue())
        m = PRINTED.match(out.getvalue().strip().splitlines()[-1])
        assert m, out.getvalue()
        return {
            "scenario": m["scenario"],
            "policy": m["policy"],
            "end_reason": m["end"],
            "stopping_distance_m": round(float(m["d"]), 1),
        }
    raise ValueError(f"not a figure command: {command}")


def differences(expected, actual, where: str = "") -> list[str]:
    """Where ``actual`` differs from ``expected`` (floats: by more than one unit of the last stored
    decimal, :data:`DIGITS`, or 0.1 m; integers and strings exactly)."""
    if isinstance(expected, dict) and isinstance(actual, dict):
        out = [f"{where}.{k}: missing" for k in expected if k not in actual]
        out += [f"{where}.{k}: not in figures.json" for k in actual if k not in expected]
        for k in expected.keys() & actual.keys():
            out += differences(expected[k], actual[k], f"{where}.{k}")
        return out
    if isinstance(expected, float) and isinstance(actual, (int, float)) and not isinstance(actual, bool):
        if where.endswith("_m"):  # (a distance in metres: 0.1 m, as printed)
            tol = 0.1
        elif abs(expected) >= 0.01:
            tol = 10.0**-DIGITS
        else:  # (2 significant digits)
            tol = max(0.05 * abs(expected), 1e-12 if expected else 0.0)
        ok = math.isclose(expected, actual, rel_tol=0, abs_tol=tol * 1.0001)
        return [] if ok else [f"{where}: figure {expected}, now {actual}"]
    return [] if expected == actual else [f"{where}: figure {expected!r}, now {actual!r}"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with docs/figures.json only, draw nothing")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    os.chdir(ROOT)  # (the captions' paths are relative to the repository root)
    figures = caption_commands()
    committed = json.loads(DATA.read_text()) if DATA.exists() else {}
    data, bad = {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for png, commands in figures.items():
            if len({_same_figure(c) for c in commands}) > 1:
                raise SystemExit(f"{png}: the captions draw it with different commands: {commands}")
            values = figure_data(commands[0], Path(tmp), draw=not args.check)
            data[png] = {"command": commands[0], "data": values}
            diff = differences(committed.get(png, {}).get("data"), values, png)
            bad += diff
            print(f"{png}: {'drawn, ' if not args.check else ''}{'unchanged' if not diff else 'changed'}")
    if args.check:
        print("\n".join(bad) or "every figure matches docs/figures.json")
        return 1 if bad else 0
    DATA.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {DATA.relative_to(ROOT)} ({len(data)} figures)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
