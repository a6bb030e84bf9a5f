"""Every code block of the README and docs/ runs as written, and every table that a command
produces is what that command prints.

Directives, an HTML comment on the line before a block or table:

* ``<!-- doctest: skip (reason) -->``: not run (installation commands: CI runs them itself);
* ``<!-- doctest: slow (budget) -->``: run under the ``slow`` marker;
* ``<!-- doctest: budget "A" "B" -->``: run with the text A replaced by B (a smaller budget),
  under the ``slow`` marker (the full command's output is what the doc shows);
* ``<!-- table: COMMAND -->`` / ``<!-- table(slow): COMMAND -->``: every row of the table that
  follows is a line of COMMAND's output (run in a temporary folder that links the committed
  ``benchmarks/``).

Python blocks run in a fresh interpreter, bash blocks in ``bash -euo pipefail``, both in a
temporary folder (so files they write land there) that links the committed ``benchmarks/`` and
``models/``, as the repository root has them.
"""

from __future__ import annotations

import contextlib
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from exclusive import exclusive
from subproc import child_env

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
DIRECTIVE = re.compile(r"<!--\s*(doctest|table(?:\(slow\))?):\s*(.*?)\s*-->")


def _items():
    blocks, tables = [], []
    for doc in DOCS:
        lines = doc.read_text().splitlines()
        i = 0
        while i < len(lines):
            line = lines[i]
            d = DIRECTIVE.match(lines[i - 1].strip()) if i else None
            if line.startswith("```python") or line.startswith("```bash"):
                lang = line[3:].strip()
                j = i + 1
                while not lines[j].startswith("```"):
                    j += 1
                code = "\n".join(lines[i + 1 : j])
                arg = d.group(2) if d and d.group(1) == "doctest" else ""
                blocks.append((doc, i + 1, lang, code, arg))
                i = j + 1
                continue
            if line.startswith("|") and d and d.group(1).startswith("table"):
                j = i
                while j < len(lines) and lines[j].startswith("|"):
                    j += 1
                tables.append((doc, i + 1, d.group(2), d.group(1) == "table(slow)", lines[i:j]))
                i = j
                continue
            i += 1
    return blocks, tables


BLOCKS, TABLES = _items()


RAY = re.compile(r"--backend ray|\bray\.|rllib")
"""A block that starts a local Ray instance (one at a time across the xdist workers)."""


def _param(doc, line, slow, *rest, ray=False):
    marks = ([pytest.mark.slow] if slow else []) + ([pytest.mark.ray] if ray else [])
    return pytest.param(*rest, id=f"{doc.relative_to(ROOT)}:{line}", marks=marks)


def _block_params():
    out = []
    for doc, line, lang, code, arg in BLOCKS:
        if arg.startswith("skip"):
            continue
        slow = arg.startswith("slow") or arg.startswith("budget")
        if arg.startswith("budget"):
            for a, b in re.findall(r'"([^"]*)"\s+"([^"]*)"', arg):
                assert a in code, f"{doc}:{line}: budget text {a!r} not in the block"
                code = code.replace(a, b)
        if lang == "bash" and "```" in code:
            raise AssertionError(f"{doc}:{line}: unterminated block")
        out.append(_param(doc, line, slow, lang, code, ray=RAY.search(code) is not None))
    return out


@pytest.mark.parametrize("lang, code", _block_params())
def test_code_block_runs_as_written(lang, code, tmp_path):
    for shipped in ("benchmarks", "models", "examples"):  # the README runs from the repository root
        (tmp_path / shipped).symlink_to(ROOT / shipped)
    if lang == "python":
        cmd = [sys.executable, "-c", code]
    else:
        cmd = ["bash", "-euo", "pipefail", "-c", code]
    with exclusive("ray") if RAY.search(code) else contextlib.nullcontext():  # (one local Ray instance at a time)
        p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=1200, env=child_env())
    assert p.returncode == 0, f"exit {p.returncode}\n--- stdout\n{p.stdout[-3000:]}\n--- stderr\n{p.stderr[-3000:]}"


@pytest.mark.parametrize("command, rows", [_param(doc, line, slow, cmd, rows) for doc, line, cmd, slow, rows in TABLES])
def test_documented_table_is_the_command_output(command, rows, tmp_path):
    (tmp_path / "benchmarks").symlink_to(ROOT / "benchmarks")  # a table may read the committed results
    cmd = shlex.split(command)
    p = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=1800, env=child_env())
    assert p.returncode == 0, p.stderr[-3000:]
    printed = {ln.strip() for ln in p.stdout.splitlines()}
    missing = [r for r in rows[2:] if r.strip() not in printed]  # data rows (the header may be reworded)
    assert missing == [], f"rows not in the output of {command!r}:\n" + "\n".join(missing[:10])


def test_every_doc_block_is_collected():
    assert len(BLOCKS) >= 8 and len(TABLES) >= 2
    for doc, line, _, code, _ in BLOCKS:
        assert code.strip(), f"{doc}:{line}: empty block"
