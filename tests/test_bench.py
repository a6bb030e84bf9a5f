"""brake speed runs end to end (a smoke test: no timing is asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from subproc import child_env

from train.speed import Figure, markdown_table


@pytest.mark.slow
@pytest.mark.sb3
def test_bench_quick_writes_table_and_json(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run(  # (--quick has no Ray row: test_ray.py runs it on its instance)
        [sys.executable, "-m", "train.cli", "speed", "--quick", "--json", str(out)],
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "[ray: skipped by --quick" in r.stderr
    assert "| figure | value | unit | reference | reference value | ratio | notes |" in r.stdout
    doc = json.loads(out.read_text())
    assert doc["machine"]["cores"] >= 1
    names = {f["name"] for f in doc["results"]}
    for expected in (
        "single env step",
        "vector env K=16",
        "PPO adapter 64 envs",
        "PPO v1 slip, adapter 64 envs",
        "PID landing, compiled fast path",
        "import + first step, warm cache",
        "vector env K=64, 5 physics sub-steps",
        "4 nominal PID lives recording their traces, 16 lanes (the default, 1 core)",
        "HUMS per Monte Carlo landing (8 recorded landings, 1 core)",
    ):
        assert expected in names
    for f in doc["results"]:
        assert set(f) >= {"name", "value", "unit", "reference", "ratio"}
        assert f["value"] > 0
    lock = [f for f in doc["results"] if "lockstep" in f["name"]]
    assert len(lock) == 3 and "identical lives" in lock[1]["note"]  # lockstep lives == one by one
    assert "SB3 model" in lock[2]["name"] and lock[2]["unit"] == "landings/s"  # (models/ppo_direct.zip here)


def test_markdown_table():
    t = markdown_table([Figure("a", 1.5, "us", "b", 3.0, 0.5), Figure("c", 2e6, "x")])
    assert "| a | 1.5 | us | b | 3 | 0.5 |  |" in t
    assert "| c | 2e+06 | x |  |  |  |  |" in t
