"""The documentation's figures reproduce from their captions.

Every figure of the README and docs/ whose caption names a ``brake ...`` command writing a PNG is
listed in ``docs/figures.json`` with the numbers it plots, written when it was last drawn
(``python tools/regen_figures.py``). Each test runs the caption's command again, its data path only
(``brake life one`` with ``--json`` instead of ``--plot``, ``brake render`` into a temporary
folder), and compares: a figure whose data has moved fails here, not silently in the README.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import regen_figures  # noqa: E402

COMMITTED = json.loads(regen_figures.DATA.read_text())
CAPTIONS = regen_figures.caption_commands()

REGEN = "python tools/regen_figures.py (then commit the PNGs with docs/figures.json)"


def test_every_caption_figure_is_in_figures_json():
    assert len(CAPTIONS) >= 3, CAPTIONS  # the README's two figures and docs/monitor.md's Fig. 6
    assert sorted(CAPTIONS) == sorted(COMMITTED), f"figures.json does not list the captions' figures: {REGEN}"
    for png, commands in CAPTIONS.items():
        assert (ROOT / png).is_file(), png
        assert COMMITTED[png]["command"] in commands, f"{png}: its caption's command changed: {REGEN}"
        same = {regen_figures._same_figure(c) for c in commands}
        assert len(same) == 1, f"{png}: the captions draw it with different commands: {commands}"


@pytest.mark.pin
@pytest.mark.parametrize("png", sorted(COMMITTED))
def test_figure_data_is_what_its_command_gives(png, tmp_path):
    entry = COMMITTED[png]
    data = regen_figures.figure_data(entry["command"], tmp_path)
    diff = regen_figures.differences(entry["data"], data, png)
    assert diff == [], f"{png} is stale ({REGEN}):\n" + "\n".join(diff)


@pytest.mark.parametrize("png", sorted(p for p, e in COMMITTED.items() if "life_landings" in e["data"]))
def test_life_figures_plot_one_value_per_landing(png):
    d = COMMITTED[png]["data"]
    assert set(d["series_length"].values()) == {d["life_landings"]}
    assert d["flagged_landings"] <= d["life_landings"]
    if d["first_flag"] is not None:
        assert d["onset_landing"] is None or d["first_flag"] >= d["onset_landing"]


def test_differences_flag_a_moved_number():
    d = {"life_landings": 157, "rul_est": {"last": 0.0016}, "rul_err_max": 2.7e-05, "stopping_distance_m": 319.1}
    assert regen_figures.differences(d, json.loads(json.dumps(d))) == []
    assert regen_figures.differences(d, {**d, "stopping_distance_m": 319.2}) == []  # (as printed: 0.1 m)
    assert regen_figures.differences(d, {**d, "life_landings": 158}) != []
    assert regen_figures.differences(d, {**d, "rul_est": {"last": 0.0018}}) != []
    assert regen_figures.differences(d, {**d, "rul_err_max": 3.1e-05}) != []
    assert regen_figures.differences(d, {**d, "stopping_distance_m": 319.3}) != []
