"""brake report benchmark checks every benchmark.json it reads: a file that is not the document
brake benchmark writes (wrong types, missing keys, values out of range, NaN, not UTF-8, absent) is a
one-line error naming the file and the field, exit code 2, never a traceback or an impossible table."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from train.reports.benchmark import check_benchmark, main

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = sorted((ROOT / "benchmarks").glob("*/benchmark.json"))
PID = json.loads((ROOT / "benchmarks" / "pid" / "benchmark.json").read_text())
AGENT = json.loads((ROOT / "benchmarks" / "ppo_slip" / "benchmark.json").read_text())


def _set(doc: dict, path: str, value) -> dict:
    """``doc`` with the value at ``path`` (keys and list indices joined by ``/``) replaced
    (``"|del"``: removed)."""
    doc = copy.deepcopy(doc)
    *keys, last = path.split("/")
    d = doc
    for k in keys:
        d = d[int(k)] if isinstance(d, list) else d[k]
    if value == "|del":
        del d[last]
    else:
        d[int(last) if isinstance(d, list) else last] = value
    return doc


def _text(doc) -> bytes:
    return json.dumps(doc).encode()


CASES = {
    # id: (file bytes, or None for a folder without benchmark.json; what the error line names)
    "json-list": (b"[1, 2]\n", ["the document", "JSON object"]),
    "json-null": (b"null\n", ["the document", "JSON object"]),
    "missing-aggregate": (_text(_set(PID, "aggregate", "|del")), ["aggregate is missing"]),
    "missing-stop-rate": (_text(_set(PID, "aggregate/stop_rate", "|del")), ["aggregate.stop_rate is missing"]),
    "rate-minus-1": (_text(_set(PID, "aggregate/stop_rate/mean", -1)), ["aggregate.stop_rate.mean", "[0, 1]", "-1"]),
    "rate-1.5": (_text(_set(PID, "aggregate/lock_rate/iqm", 1.5)), ["aggregate.lock_rate.iqm", "[0, 1]", "1.5"]),
    "nan-literal": (
        _text(PID).replace(b'"mean": 1.0', b'"mean": NaN', 1),
        ["aggregate.stop_rate.mean", "NaN"],
    ),
    "nan-in-a-number": (_text(PID).replace(b'"wall_s": ', b'"wall_s": NaN, "x": ', 1), ["wall_s", "NaN"]),
    "infinity-anywhere": (
        _text(PID).replace(b'"eval_seeds": {', b'"eval_seeds": {"9": [Infinity], ', 1),
        ["eval_seeds.9[0]", "finite", "Infinity"],
    ),
    "string-for-number": (
        _text(_set(PID, "aggregate/return/mean", "0.5")),
        ["aggregate.return.mean", "a number", '"0.5"'],
    ),
    "null-for-required-number": (
        _text(_set(PID, "aggregate/stop_rate/mean", None)),
        ["aggregate.stop_rate.mean", "got null"],
    ),
    "null-for-episodes": (_text(_set(PID, "episodes", None)), ["episodes", "got null"]),
    "negative-ratio": (
        _text(_set(PID, "aggregate/stopping_distance_m_vs_pid/iqm", -0.5)),
        ["aggregate.stopping_distance_m_vs_pid.iqm", ">= 0"],
    ),
    "probability-above-1": (
        _text(_set(AGENT, "probability_of_improvement_over_pid/return/p", 2.0)),
        ["probability_of_improvement_over_pid.return.p", "[0, 1]"],
    ),
    "seeds-empty": (_text(_set(PID, "seeds", [])), ["seeds", "non-empty"]),
    "seeds-not-a-list": (_text(_set(PID, "seeds", 5)), ["seeds", "a list"]),
    "episodes-a-float": (_text(_set(PID, "episodes", 2.5)), ["episodes", "an integer"]),
    "lifetime-negative-count": (
        _text(_set(PID, "lifetimes/0/false_alarms", -3)),
        ["lifetimes[0].false_alarms", ">= 0", "-3"],
    ),
    "lifetime-null-count": (_text(_set(PID, "lifetimes/1/landings", None)), ["lifetimes[1].landings", "got null"]),
    "by-wear-rate": (_text(_set(PID, "by_wear/0.5/lock_rate/mean", -0.1)), ["by_wear.0.5.lock_rate.mean", "[0, 1]"]),
    "clean-seed-unknown": (_text(_set(PID, "seeds_all_stopped_no_lock", [0, 9])), ["seeds_all_stopped_no_lock[1]"]),
    "not-utf8": (b'{"agent": "\xff\xfe"}', ["not UTF-8"]),
    "not-json": (b'{"agent": ', ["corrupt"]),
    "no-benchmark-json": (None, ["does not exist"]),
}


def _one_line_error(args: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as e:
        main(args)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert e.value.code == 2, captured.err
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    assert not captured.out  # no table of impossible numbers
    return lines[0]


@pytest.mark.parametrize("case", list(CASES))
def test_a_hostile_benchmark_json_is_one_line_naming_file_and_field(case, tmp_path, capsys):
    data, named = CASES[case]
    folder = tmp_path / "bm"
    folder.mkdir()
    if data is not None:
        (folder / "benchmark.json").write_bytes(data)
    line = _one_line_error([str(ROOT / "benchmarks" / "pid"), str(folder)], capsys)
    assert line.startswith("brake report benchmark: error: ")
    assert str(folder / "benchmark.json") in line
    for word in named:
        assert word in line, (word, line)


def test_the_field_is_named_with_the_range_it_breaks(tmp_path, capsys):
    (tmp_path / "benchmark.json").write_bytes(_text(_set(PID, "aggregate/stop_rate/mean", -1)))
    line = _one_line_error([str(tmp_path)], capsys)
    assert f"{tmp_path / 'benchmark.json'}: aggregate.stop_rate.mean must be a number in [0, 1], got -1" in line


def test_every_committed_benchmark_json_validates():
    assert len(COMMITTED) >= 10
    for p in COMMITTED:
        assert check_benchmark(json.loads(p.read_text())) is None, p


def test_the_nulls_the_protocol_writes_are_allowed(tmp_path, capsys):
    """An undefined statistic (no landing stopped, a ratio to nothing, an aggregate over no scenario,
    a probability over no common scenario) is null in benchmark.json and prints as ``-``."""
    undefined = {s: None for s in ("iqm", "ci_low", "ci_high", "mean", "mean_ci_low", "mean_ci_high")}
    doc = _set(AGENT, "aggregate/stopping_distance_m_vs_pid", {**undefined, "n_tasks": 0})
    doc = _set(doc, "aggregate/stopping_distance_m", {**undefined, "n_tasks": 0})
    doc = _set(doc, "probability_of_improvement_over_pid/return", {"p": None, "ci_low": None, "ci_high": None})
    doc = _set(doc, "per_seed/0/stopping_distance_m", None)
    doc = _set(doc, "families/0/stopping_time_s", None)
    assert check_benchmark(doc) is None
    (tmp_path / "benchmark.json").write_bytes(_text(doc))
    assert main([str(tmp_path), "--columns", "agent,dist,pi"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "| ppo_slip | - | - |"
    # but a rate over scenarios (n_tasks > 0) is never undefined
    assert "got null" in check_benchmark(_set(AGENT, "aggregate/lock_rate/mean", None))
