"""The README's reference-PID table is what ``brake-eval --policy pid --scenarios all --seed 0`` prints."""

from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "docs" / "training.md"


@pytest.mark.pin
def test_readme_pid_table_matches_brake_eval(pid_eval):
    doc, printed, _ = pid_eval
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 10 and "/" in cells[0] and cells[1] in ("yes", "no"):
            rows[cells[0]] = line.strip()
    assert len(rows) == 32
    table = {ln.split("|")[1].strip(): ln.strip() for ln in printed.splitlines() if ln.startswith("| ") and "/" in ln}
    for r in doc["records"]:
        assert rows[r["scenario"]] == table[r["scenario"]], r["scenario"]  # the README row is the printed row
    summary_line = printed.strip().splitlines()[-1]
    assert summary_line in README.read_text()
