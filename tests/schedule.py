"""Longest tests first, dealt across pytest-xdist's workers (a pytest plugin, see conftest.py).

``--dist worksteal`` hands each worker a contiguous share of the collection and lets an idle
worker steal from the tail of another's queue. With the collection in file order, the minute-long
checks (recalibration, the Radau references on ice, the documented Monte Carlo) can end up
together at the end of one worker's share while the other worker has gone idle. Here the items
are sorted by their duration in ``tests/durations.json`` (longest first; tests missing from it
count :data:`DEFAULT_S`), dealt round-robin into one list per worker, and the lists concatenated,
so that each worker starts on its share of the long checks and the short ones balance the end.
The tests of a module that share a module- or class-scoped fixture (a local Ray instance, a
flown life) move as one unit, in file order, so that the fixture is still set up once; so do
all the tests marked ``ray`` (each holds the machine's one local Ray instance: on two workers at
once, one would wait for the other's lock).
The order is a function of the collection and the file only, the same on every worker, as
xdist requires. Without xdist the file order is kept.

``pytest --store-durations`` rewrites ``tests/durations.json`` from the run (setup + call +
teardown of each test, seconds, rounded to 0.1; atomically). A stale file only changes the
order, never a result.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pytest

DURATIONS = Path(__file__).with_name("durations.json")
DEFAULT_S = 0.5
"""The duration assumed for a test the file does not list (most tests take under a second)."""


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--store-durations", action="store_true", help="rewrite tests/durations.json from this run")


def _workers(config: pytest.Config) -> int:
    n = os.environ.get("PYTEST_XDIST_WORKER_COUNT")  # (set in the workers, where collection runs)
    return int(n) if n and n.isdigit() else 1


def _known() -> dict[str, float]:
    try:
        data = json.loads(DURATIONS.read_text())
    except (OSError, ValueError):
        return {}
    return {str(k): float(v) for k, v in data.items()} if isinstance(data, dict) else {}


def order(nodeids: list[str], units: list[str], durations: dict[str, float], workers: int) -> list[int]:
    """The indices of ``nodeids`` in the order to run them: ``units[i]`` names the unit test i
    moves with (see the module docstring)."""
    if workers < 2:
        return list(range(len(nodeids)))
    groups: dict[str, list[int]] = {}
    for i, u in enumerate(units):
        groups.setdefault(u, []).append(i)
    cost = {u: sum(durations.get(nodeids[i], DEFAULT_S) for i in ix) for u, ix in groups.items()}
    ranked = sorted(groups, key=lambda u: (-cost[u], groups[u][0]))
    return [i for w in range(workers) for u in ranked[w::workers] for i in groups[u]]


def _unit(item: pytest.Item) -> str:
    """The test's own id, its module's where it uses a module- or class-scoped fixture, or
    ``"ray"`` for a test marked ``ray``."""
    if item.get_closest_marker("ray") is not None:
        return "ray"
    info = getattr(item, "_fixtureinfo", None)
    defs = getattr(info, "name2fixturedefs", {}) or {}
    shared = any(d.scope in ("module", "class", "package") for ds in defs.values() for d in ds)
    return item.nodeid.split("::")[0] if shared else item.nodeid


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    workers = _workers(config)
    if workers > 1:
        ids = [it.nodeid for it in items]
        items[:] = [items[i] for i in order(ids, [_unit(it) for it in items], _known(), workers)]


_seen: dict[str, float] = {}


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    _seen[report.nodeid] = _seen.get(report.nodeid, 0.0) + float(report.duration)


def pytest_sessionfinish(session: pytest.Session) -> None:
    config = session.config
    if not config.getoption("--store-durations") or os.environ.get("PYTEST_XDIST_WORKER"):
        return  # (the controller gathers every worker's reports and writes once)
    data = {k: round(v, 1) for k, v in sorted(_seen.items())}
    fd, tmp = tempfile.mkstemp(dir=DURATIONS.parent, prefix=".durations.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f, indent=0, sort_keys=True)
        f.write("\n")
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, DURATIONS)
