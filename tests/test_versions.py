"""One version: the package, CITATION.cff, the CHANGELOG's newest entry and the env's Version History agree."""

from __future__ import annotations

import re
from pathlib import Path

import brake_env
from brake_env.env import AircraftBrakeEnv

ROOT = Path(__file__).resolve().parents[1]


def _key(v: str) -> tuple[int, ...]:
    return tuple(int(x) for x in v.split("."))


def test_the_version_is_stated_once_and_followed():
    v = brake_env.__version__
    assert re.fullmatch(r"\d+\.\d+\.\d+", v)
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text(), "pyproject reads brake_env.__version__"
    assert re.search(rf"^version: {re.escape(v)}$", (ROOT / "CITATION.cff").read_text(), re.M), "CITATION.cff"
    entries = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert entries and entries[0] == v, "the CHANGELOG's newest entry is the package version"
    assert entries == sorted(entries, key=_key, reverse=True), "CHANGELOG entries newest first"


def test_version_history_names_no_release_after_the_package():
    history = AircraftBrakeEnv.__doc__.split("## Version History", 1)[1]
    changelog = (ROOT / "CHANGELOG.md").read_text()
    released = set(re.findall(r"^## \[(\d+\.\d+)\.\d+\]", changelog, re.M))
    named = set(re.findall(r"(?:\* |[Ss]ince |\()(\d+\.\d+)(?=[ ):])", history))  # "* 0.4 (", "v1 (0.2)", "Since 0.2:"
    assert named, "the Version History names the kit's releases"
    current = _key(brake_env.__version__)[:2]
    for n in named:
        assert _key(n) <= current, f"the Version History names {n}, after the package's {brake_env.__version__}"
        assert n in released, f"the Version History names {n}, which the CHANGELOG does not have"
