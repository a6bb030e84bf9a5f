"""Tests that run child processes pass without an activated venv (issue 21, item 18).

``/path/to/venv/bin/python -m pytest`` without ``activate`` leaves the venv's ``bin/`` off ``PATH``:
a documented bash block (``brake eval ...``) or a table's command must still find the console
scripts of the interpreter that runs the tests.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest
from subproc import child_env

BIN = os.path.dirname(sys.executable)
HAS_SCRIPTS = (Path(BIN) / "brake").is_file()


def _stripped_path() -> str:
    """``PATH`` without any folder holding the kit's console scripts (as before ``activate``)."""
    keep = [p for p in os.environ.get("PATH", "").split(os.pathsep) if p and not (Path(p) / "brake").exists()]
    return os.pathsep.join(keep or ["/usr/bin", "/bin"])


@pytest.fixture
def unactivated(monkeypatch):
    monkeypatch.setenv("PATH", _stripped_path())
    monkeypatch.delenv("VIRTUAL_ENV", raising=False)
    assert shutil.which("brake") is None


def test_child_env_puts_the_interpreters_bin_first(unactivated):
    env = child_env(FOO="1")
    parts = env["PATH"].split(os.pathsep)
    assert parts[0] == BIN and parts.count(BIN) == 1 and env["FOO"] == "1"
    assert child_env({"PATH": BIN})["PATH"] == BIN


@pytest.mark.skipif(not HAS_SCRIPTS, reason="the interpreter has no console scripts (not an installed venv)")
def test_documented_bash_block_finds_console_scripts_without_activate(unactivated, tmp_path):
    """tests/test_docs.py's bash blocks run ``brake`` commands: with the venv off PATH they must work."""
    import test_docs

    test_docs.test_code_block_runs_as_written("bash", "brake eval --help >/dev/null\nbrake train --help >/dev/null",
                                              tmp_path)  # fmt: skip


@pytest.mark.skipif(not HAS_SCRIPTS, reason="the interpreter has no console scripts (not an installed venv)")
def test_documented_table_command_finds_console_scripts_without_activate(unactivated, tmp_path):
    import test_docs

    rows = ["| h |", "|---|"]  # (no data rows: only that the command runs)
    test_docs.test_documented_table_is_the_command_output("brake fit calibrate --help", rows, tmp_path)
