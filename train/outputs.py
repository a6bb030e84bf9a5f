"""What the tools write: result tables (JSON, CSV, markdown), figures, and the fits' write-or-check."""

from __future__ import annotations

import argparse
import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from brake_env import cli
from brake_env.files import atomic_open, write_json


def write_outputs(
    records: Sequence[dict[str, Any]],
    summary: dict[str, Any],
    json_path: Path | None,
    csv_path: Path | None,
    extra: dict | None = None,
) -> None:
    """The records and summary as JSON, the records as CSV (each file written atomically)."""
    if json_path:
        write_json(json_path, {**(extra or {}), "records": list(records), "summary": summary})
    if csv_path and records:
        write_csv(csv_path, records)


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows of dicts as CSV (the first row's keys are the columns), written atomically; a non-finite
    number is written as the markdown tables print it, ``-`` (:func:`brake_env.cli.csv_value`)."""
    with atomic_open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: cli.csv_value(v) for k, v in r.items()} for r in rows)


markdown_table = cli.markdown_table


def fit_parser(prog: str, doc: str | None, what: str) -> argparse.ArgumentParser:
    """The parser of a fit script that writes one shipped file: ``--check`` (``what`` names the
    file's content in its help) and ``--out``."""
    from brake_env.reproduce import FIT_RTOL, rtol_text

    ap = argparse.ArgumentParser(prog=prog, description=doc)
    ap.add_argument(
        "--check",
        action="store_true",
        help=f"exit 1 unless the shipped {what} is reproduced (every number to a relative tolerance of "
        f"{rtol_text(FIT_RTOL)}, the rest exactly; each differing field is printed)",
    )
    ap.add_argument("--out", type=Path, default=None, help="where to write (default: the shipped file)")
    return ap


def write_figures(out: Path, figures: dict[str, bytes]) -> None:
    """Each rendered figure (file name -> PNG bytes) into ``out``, atomically."""
    for name, png in figures.items():
        with atomic_open(out / name, "wb") as f:
            f.write(png)


def write_or_check_fit(doc: dict, path: Path, check: bool, what: str, done: str, rtol: float | None = None) -> int:
    """The end of a calibration script: with ``check``, exit status 0 only if ``path`` holds ``doc``
    (as JSON values: a fresh fit reproduces the shipped file; every number to the relative tolerance
    ``rtol``, default :data:`brake_env.reproduce.FIT_RTOL`, the rest exactly, see
    :func:`brake_env.reproduce.compare`; each differing field is printed); else write ``doc`` there
    atomically and print ``done``. ``what`` names the file's content in the messages."""
    import json

    from brake_env.files import atomic_write_text, read_json_file
    from brake_env.reproduce import FIT_RTOL
    from brake_env.reproduce import check as check_doc

    text = json.dumps(doc, indent=2, sort_keys=True) + "\n"
    if check:
        if not path.is_file():
            print(f"{path} does not exist: nothing to compare a fresh fit with")
            return 1
        try:
            shipped = read_json_file(path, what)
        except ValueError as exc:
            print(exc)
            return 1
        return check_doc(shipped, json.loads(text), FIT_RTOL if rtol is None else rtol, what, str(path))
    atomic_write_text(path, text)
    print(f"{path}: {done}")
    return 0
