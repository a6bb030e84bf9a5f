"""The README is a front door (short, its links resolve, its headline table pinned), and the tables
it moved to docs/ are still what their commands print."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TRAINING = ROOT / "docs" / "training.md"
DOCS = [README, *sorted((ROOT / "docs").glob("*.md"))]
DIRECTIVE = re.compile(r"<!--\s*table(?:\(slow\))?:\s*(.*?)\s*-->")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
HEADLINE = (
    "brake report benchmark benchmarks/pid benchmarks/pid-adaptive benchmarks/ppo_slip "
    "benchmarks/ppo_residual benchmarks/ppo_direct benchmarks/sac_direct benchmarks/sbx_sac_direct "
    "benchmarks/ppo_lstm_direct "
    "--columns agent,stop,lock,clean,dist,brake,tire,pi,life"
)


@pytest.mark.pin
def test_readme_pid_table_matches_brake_eval(pid_eval):
    """docs/training.md's reference-PID table is what ``brake eval --policy pid --scenarios all --seed 0`` prints."""
    doc, printed, _ = pid_eval
    rows = {}
    for line in TRAINING.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 10 and "/" in cells[0] and cells[1] in ("yes", "no"):
            rows[cells[0]] = line.strip()
    assert len(rows) == 32
    table = {ln.split("|")[1].strip(): ln.strip() for ln in printed.splitlines() if ln.startswith("| ") and "/" in ln}
    for r in doc["records"]:
        assert rows[r["scenario"]] == table[r["scenario"]], r["scenario"]  # the doc's row is the printed row
    summary_line = printed.strip().splitlines()[-1]
    assert summary_line in TRAINING.read_text()


def test_readme_is_a_front_door():
    text = README.read_text()
    assert len(text.splitlines()) <= 150, "README.md: at most 150 lines; move the rest to docs/"
    for section in ("## Install", "## Quick start", "## Three tasks", "## Results", "## Command-line tools",
                    "## Documentation"):  # fmt: skip
        assert f"\n{section}\n" in text, section
    for extra in ("[train]", "[benchmark]", "[ray]", "[dataset]", "[test]"):
        assert f"`{extra}`" in text, f"the install section names the {extra} extra"
    start = 'pip install torch==2.13.0 && pip install -e ".[test]"'
    test_line = [ln for ln in text.splitlines() if ln.startswith(start)]
    assert len(test_line) == 1 and "python -m pytest" in test_line[0], "the test command, on one line"
    assert "```python\n" in text and 'gym.make("brake_env/AircraftBrake-v1")' in text  # the quick start runs
    linked = set(re.findall(r"\]\(docs/([\w.-]+\.md)", text))
    assert linked >= {p.name for p in (ROOT / "docs").glob("*.md")}, "the README links every docs/ page"


def test_ci_runs_the_readme_test_command():
    """``.ci/run`` runs exactly the test command the README gives (after the README's install line)."""
    start = 'pip install torch==2.13.0 && pip install -e ".[test]" && '
    readme_cmd = next(ln for ln in README.read_text().splitlines() if ln.startswith(start))[len(start) :]
    ci = [ln.strip() for ln in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert readme_cmd in ci, f".ci/run does not run the README's test command {readme_cmd!r}"
    assert "-n auto" in readme_cmd, "the suite runs on every core (pytest-xdist): docs/development.md"


def _tables(doc: Path) -> list[str]:
    return [m.group(1) for m in map(DIRECTIVE.match, doc.read_text().splitlines()) if m]


def test_headline_table_is_pinned_and_the_moved_tables_still_are():
    """The README's headline rows are checked by tests/test_docs.py (a ``table:`` directive), and so
    are the tables moved to docs/results.md."""
    assert _tables(README) == [HEADLINE]
    results = _tables(ROOT / "docs" / "results.md")
    assert HEADLINE.split(" --columns")[0] + " benchmarks/ppo_direct_aged benchmarks/ppo_direct_health" in results
    arms = "benchmarks/ppo_direct_aged benchmarks/ppo_direct_health " + (
        "benchmarks/ppo_direct_aged_remaining benchmarks/ppo_direct_health_remaining"
    )
    assert f"brake report benchmark {arms} --by-wear" in results
    cols = "agent,stop,lock,clean,dist,brake,tire,life,alarms"
    assert f"brake report benchmark benchmarks/pid {arms} --columns {cols}" in results
    faults = {"brake faults --show benchmarks/faults", "brake faults --show benchmarks/faults-pressure-bias"}
    assert faults <= set(results)


def test_headline_columns_are_the_full_tables_cells(capsys):
    """``--columns`` picks columns of the full table, cell for cell, in the order given."""
    from train.reports.benchmark import COLUMNS, main

    folders = ["benchmarks/pid", "benchmarks/ppo_slip"]
    assert main([str(ROOT / f) for f in folders]) == 0
    full = [ln.strip().strip("|").split("|") for ln in capsys.readouterr().out.splitlines()]
    keys = [k for k, _, _ in COLUMNS]
    pick = ["pi", "agent", "clean"]
    assert main([*(str(ROOT / f) for f in folders), "--columns", ",".join(pick)]) == 0
    some = [ln.strip().strip("|").split("|") for ln in capsys.readouterr().out.splitlines()]
    assert len(some) == len(full) == 4
    for a, b in zip(full, some, strict=True):
        assert [a[keys.index(k)].strip() for k in pick] == [c.strip() for c in b]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--columns", "agent,nope"], "--columns: unknown column 'nope'"),
        (["--columns", ""], "--columns: unknown column ''"),
        (["--columns", "agent,agent"], "--columns: a column is named twice"),
        (["--columns", "agent", "--by-wear"], "--columns: the --by-wear table has fixed columns"),
    ],
)
def test_bad_columns_are_one_line_errors(args, message, capsys):
    from train.reports.benchmark import main

    with pytest.raises(SystemExit) as e:
        main([str(ROOT / "benchmarks" / "pid"), *args])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and message in err and len(err.splitlines()) == 1 and "Traceback" not in err


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _prose(doc: Path):
    """(line number, line) outside fenced code blocks."""
    fence = False
    for i, line in enumerate(doc.read_text().splitlines(), 1):
        if line.startswith("```"):
            fence = not fence
        elif not fence:
            yield i, line


def _anchors(doc: Path) -> set[str]:
    out, seen = set(), {}
    for _, line in _prose(doc):
        m = re.match(r"#{1,6}\s+(.*)", line)
        if m:
            s = _slug(m.group(1))
            n = seen[s] = seen.get(s, -1) + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def test_relative_links_resolve():
    """Every relative link and image of the README and docs/ names a file that exists (and a heading
    of it, for ``page.md#anchor``)."""
    bad = []
    for doc in DOCS:
        for i, line in _prose(doc):
            for target in LINK.findall(re.sub(r"`[^`]*`", "", line)):  # not inside inline code
                if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:
                    continue
                path, _, frag = target.partition("#")
                dest = (doc.parent / path).resolve() if path else doc
                if not dest.exists():
                    bad.append(f"{doc.relative_to(ROOT)}:{i}: {target}")
                elif frag and dest.suffix == ".md" and frag not in _anchors(dest):
                    bad.append(f"{doc.relative_to(ROOT)}:{i}: {target} (no such heading)")
    assert bad == []
