"""Every table of the kit prints an undefined number as "-", markdown and CSV alike (issue 21, item 16)."""

from __future__ import annotations

import copy
import csv
import json
import math
from pathlib import Path

import pytest

from brake_env import cli
from train.outputs import write_csv
from train.protocol import METRICS, format_ci, summary_markdown

ROOT = Path(__file__).resolve().parents[1]
NAN, INF = float("nan"), float("inf")


def _doc(undefined) -> dict:
    doc = json.loads((ROOT / "benchmarks" / "sac_direct" / "benchmark.json").read_text())
    doc = copy.deepcopy(doc)
    for r in doc["families"]:  # e.g. no stopped landing on ice: no mean stopping distance
        r["stopping_distance_m"] = undefined
        r["stopping_time_s"] = undefined
    doc["aggregate"]["stopping_distance_m"]["ci_low"] = undefined
    doc["probability_of_improvement_over_pid"]["return"] = {"p": undefined, "ci_low": undefined, "ci_high": undefined}
    return doc


def _no_nan(text: str) -> None:
    low = text.lower()
    assert "nan" not in low.replace("nominal", "") and " inf" not in low and "|inf" not in low, text


@pytest.mark.parametrize("undefined", [NAN, INF, -INF, None], ids=["nan", "inf", "-inf", "null"])
def test_summary_md_prints_undefined_as_dash(undefined):
    md = summary_markdown(_doc(undefined))
    _no_nan(md)
    fam = [ln for ln in md.splitlines() if ln.startswith("| dry_asphalt |")]
    assert len(fam) == 1 and fam[0].split("|")[2:5] == [" 0.792 ", " 0.000 ", " - "]


@pytest.mark.parametrize("undefined", [NAN, INF, -INF], ids=["nan", "inf", "-inf"])
def test_families_and_seeds_csv_print_undefined_as_dash(tmp_path, undefined):
    rows = _doc(undefined)["families"]
    write_csv(tmp_path / "families.csv", rows)
    text = (tmp_path / "families.csv").read_text()
    _no_nan(text)
    got = list(csv.DictReader(text.splitlines()))
    assert got[0]["stopping_distance_m"] == "-" and float(got[0]["stop_rate"]) == rows[0]["stop_rate"]
    assert set(got[0]) == {"family", *METRICS}


def test_one_formatter_for_markdown_cells_and_intervals():
    rows = [{"a": NAN, "b": INF, "c": 1.23456, "d": None, "e": True, "f": NAN}]
    cols = [("a", "a", ".3f"), ("b", "b", ".1f"), ("c", "c", ".2f"), ("d", "d", ".2f"), ("e", "e", ""),
            ("f", "f", lambda v: f"{v:.1f} %")]  # fmt: skip
    assert cli.markdown_table(rows, cols).splitlines()[-1] == "| - | - | 1.23 |  | yes | - |"
    assert cli.format_number(NAN, ".3f") == cli.format_number(-INF, "") == "-"
    assert cli.format_number(2, "d") == "2" and cli.format_number(0.5, ".1f") == "0.5"
    assert format_ci({"iqm": 1.0, "ci_low": NAN, "ci_high": 2.0}, fmt=".1f") == "1.0 [-, 2.0]"
    assert format_ci({"iqm": NAN, "ci_low": 0.0, "ci_high": 2.0}) == "-"
    assert not math.isnan(float(cli.format_number(1e-300, ".3g")))


def test_benchmark_table_row_prints_undefined_as_dash():
    from train.reports.benchmark import row

    doc = _doc(NAN)
    doc["lifetimes"] = [{"landings": NAN, "tire_replacements": 1, "lock_events": 0, "false_alarms": 0}]
    r = row(doc)
    assert r["pi"] == "-" and r["life"] == "-" and r["tires"] == "1.0"
    for v in r.values():
        _no_nan(str(v))


def test_lifetime_monte_carlo_table_prints_undefined_as_dash():
    from train.montecarlo import _fmt, _life

    assert _fmt(NAN, ".2f") == _fmt(None, ".2f") == "-"
    s = {"life_mean": NAN, "life_mean_ci95": [NAN, 3.0], "life_min": 1, "life_max": 2, "life_n": 1, "n": 1}
    assert _life(s) == "- [-, 3.0] (1-2)"


def test_shipped_benchmark_csvs_have_no_nan():
    for p in sorted((ROOT / "benchmarks").glob("*/*.csv")):
        _no_nan(p.read_text())
