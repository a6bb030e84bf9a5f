"""The README's reference-PID table is what ``brake-eval --policy pid --scenarios all --seed 0`` prints."""

from pathlib import Path

from train.evaluate import evaluate

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_pid_table_matches_brake_eval():
    rows = {}
    for line in README.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 9 and "/" in cells[0] and cells[1] in ("yes", "no"):
            rows[cells[0]] = cells
    records, _ = evaluate("pid", "all", 0)
    assert len(rows) == 32
    for r in records:
        cells = rows[r["scenario"]]
        assert cells[1] == ("yes" if r["stopped"] else "no") and cells[2] == ("yes" if r["locked"] else "no")
        assert cells[3] == f"{r['stopping_distance_m']:.1f}" and cells[4] == f"{r['stopping_time_s']:.2f}"
        assert cells[5] == f"{r['slip_rmse']:.4f}" and cells[8] == f"{r['life_used_pct']:.3f}"
