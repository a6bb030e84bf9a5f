"""Fuzzers of the surfaces a user feeds by hand: benchmark results files, ``module:callable``
policies (their actions and hooks), and dataset folders left by other runs. Whatever the input, the
tool either works or ends in one line (exit 2): never a traceback, never a silent wrong number."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
PID_DOC = json.loads((ROOT / "benchmarks" / "pid" / "benchmark.json").read_text())

_FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)


def _paths(x, where=()):
    """Every (path, value) in a JSON document."""
    yield where, x
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _paths(v, (*where, k))
    elif isinstance(x, list):
        for j, v in enumerate(x):
            yield from _paths(v, (*where, j))


PATHS = [p for p, _ in _paths(PID_DOC) if p]
JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5), st.just([]), st.just({}), st.just([1, "a"]),
)  # fmt: skip


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    if value is _DELETE:
        del doc[path[-1]]
    else:
        doc[path[-1]] = value


_DELETE = object()


@_FUZZ
@given(edits=st.lists(st.tuples(st.sampled_from(PATHS), st.one_of(JUNK, st.just(_DELETE))), min_size=1, max_size=3))
def test_report_benchmark_on_mutated_results(edits, tmp_path_factory):
    """Random edits of a committed results file: the report prints a table whose numbers are all in
    range, or exits 2 with one line naming the file; never a traceback."""
    import contextlib
    import io

    from train.reports.benchmark import main

    doc = copy.deepcopy(PID_DOC)
    for path, value in edits:
        with contextlib.suppress(KeyError, IndexError, TypeError):
            _set(doc, path, value)
    d = tmp_path_factory.mktemp("b")
    (d / "benchmark.json").write_text(json.dumps(doc))  # (NaN and Infinity as JSON's extensions)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(d)])
        except SystemExit as exc:
            rc = exc.code
    if rc == 0:
        table = out.getvalue()
        assert "nan" not in table.lower() and "| -1" not in table and "inf" not in table.lower(), table
    else:
        lines = err.getvalue().strip().splitlines()
        assert rc == 2 and len(lines) == 1, err.getvalue()
        assert str(d / "benchmark.json") in lines[0]


# ---- policies: every way an action or a hook can go wrong ---------------------------------------

OUTPUTS = st.sampled_from(["ok", "nan", "inf", "complex", "str", "bool", "object", "shape", "raise", "none",
                           "tuple", "list", "int", "huge"])  # fmt: skip
RESETS = st.sampled_from([None, "ok", "raise", "mask-ok", "mask-raise", "two-args", "not-callable"])


def _make(out: str, reset):
    def act(obs):
        n = len(obs)
        return {
            "ok": np.zeros((n, 1)), "nan": np.full((n, 1), np.nan), "inf": np.full((n,), np.inf),
            "complex": np.zeros((n, 1), complex), "str": [["0"]] * n, "bool": np.ones((n, 1), bool),
            "object": [[object()]] * n, "shape": np.zeros((n, 2)), "none": None,
            "tuple": (np.zeros((n, 1)), None), "list": [[0.1]] * n, "int": np.zeros((n, 1), int),
            "huge": np.full((n, 1), 1e300),
        }[out] if out != "raise" else 1 / 0  # fmt: skip

    class P:
        def __call__(self, obs):
            return act(obs)

    if reset == "ok":
        P.reset = lambda self: None
    elif reset == "raise":
        P.reset = lambda self: [][1]
    elif reset == "mask-ok":
        P.reset = lambda self, mask: None
    elif reset == "mask-raise":
        P.reset = lambda self, mask: {}["x"]
    elif reset == "two-args":
        P.reset = lambda self, a, b: None
    elif reset == "not-callable":
        P.reset = 3
    return P()


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(out=OUTPUTS, reset=RESETS)
def test_any_policy_flies_or_fails_in_one_value_error(out, reset):
    """``as_policy`` and the evaluation on any hostile policy: a landing, or one ``ValueError``
    naming the policy (what every command prints in one line)."""
    from train.evaluation import evaluate
    from train.policies import as_policy

    good = out in ("ok", "tuple", "list", "int", "huge") and reset not in ("raise", "mask-raise", "two-args",
                                                                          "not-callable")  # fmt: skip
    try:
        pol = as_policy(_make(out, reset), name="fuzzed")
        records, summary = evaluate(pol, "light/dry_asphalt", 0, progress=False)
    except ValueError as exc:
        assert not good, exc
        assert "fuzzed" in str(exc) and "\n" not in str(exc)
        return
    assert good, (out, reset)
    assert len(records) == 1 and math.isfinite(records[0]["slip_rmse"])


# ---- dataset folders left by other runs ---------------------------------------------------------

pytest.importorskip("minari")


@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(
    stale=st.lists(
        st.tuples(
            st.sampled_from(["a-v0", "b-v0", "race-v0", "x.y-v0"]),
            st.sampled_from(["tmp", "old"]),
            st.text("abc123_", min_size=1, max_size=6),
            st.booleans(),
        ),
        max_size=4,
    ),  # fmt: skip
)
def test_work_folders_of_killed_runs(stale, tmp_path_factory):
    """Any mix of ``.NAME.XXXX.tmp|old`` folders (a killed run's), locked or not: a dataset write
    removes the unlocked ``.tmp`` ones, puts an ``.old`` back where its dataset is missing, keeps
    every locked one, and never loses a dataset."""
    import contextlib

    from brake_env.files import log_lock
    from train.dataset import _clean_stale

    ns = tmp_path_factory.mktemp("ns")
    locks = contextlib.ExitStack()
    made = []
    for name, kind, tag, locked in stale:
        p = ns / f".{name}.{tag}.{kind}"
        if p.exists():
            continue
        (p / "data").mkdir(parents=True)
        (p / "data" / "id").write_text(p.name)
        if locked and not (ns / f".{name}.lock").exists():
            locks.enter_context(log_lock(ns / f".{name}"))
        made.append((p, name, kind))
    with locks:
        held = {p.name[1:-5] for p in ns.glob(".*.lock")}
        _clean_stale(ns)
        for p, name, kind in made:
            if name in held:
                assert p.is_dir(), p  # a live run's: untouched
            elif kind == "tmp":
                assert not p.exists(), p
        olds = [(p, name) for p, name, kind in made if kind == "old" and name not in held]
        for name in {n for _, n in olds}:
            assert (ns / name / "data" / "id").is_file()  # one of its .old folders came back as the dataset
