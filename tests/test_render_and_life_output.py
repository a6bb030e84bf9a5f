"""``brake render`` with a failing policy, the lifetime plot's titles, and the documented fields of
``brake life``'s records (docs/monitor.md, "Fields of a life record")."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

# ---- brake render: a policy's failure is one line, exit status 2 ----------------------------

POLICIES = '''
import numpy as np


def nan_policy(obs):
    return np.full((len(obs), 1), np.nan, np.float32)


class LateNaN:
    """Brakes for 12 control steps (frames already encoded with --video), then returns NaN."""

    action_mode = "direct"

    def __init__(self):
        self.n = 0

    def reset(self):
        self.n = 0

    def __call__(self, obs):
        self.n += 1
        return np.full((len(obs), 1), np.nan if self.n > 12 else 0.0, np.float32)


class BadReset:
    action_mode = "direct"

    def reset(self):
        raise ValueError("reset needs a runway")

    def __call__(self, obs):
        return np.zeros((len(obs), 1), np.float32)
'''


@pytest.fixture
def policies(tmp_path, monkeypatch):
    (tmp_path / "render_test_policies.py").write_text(POLICIES)
    monkeypatch.syspath_prepend(str(tmp_path))
    return "render_test_policies"


def _render(argv, capsys) -> tuple[int, str]:
    from train.cli.render import main

    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("output", ["png", "video"])
@pytest.mark.parametrize(
    "attr, message",
    [
        ("nan_policy", "returned non-finite actions"),
        ("LateNaN", "returned non-finite actions"),
        ("BadReset", "reset needs a runway"),
    ],
    ids=["nan", "late-nan", "reset-raises"],
)
def test_render_reports_a_failing_policy_in_one_line(policies, tmp_path, capsys, output, attr, message):
    if output == "video":
        pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / ("landing.png" if output == "png" else "landing.mp4")
    spec = f"{policies}:{attr}"
    rc, err = _render(["--policy", spec, "--out" if output == "png" else "--video", str(out)], capsys)
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("brake render: error: ") and message in lines[0]
    assert not out.exists()


def _policy_help(ap) -> str:
    return next(a.help for a in ap._actions if "--policy" in a.option_strings)


def test_render_policy_help_lists_what_dataset_lists():
    from train.cli.dataset import build_parser as dataset_parser
    from train.cli.render import build_parser as render_parser

    text = _policy_help(render_parser())
    assert text == _policy_help(dataset_parser())
    for what in ("pid-adaptive", "its folder", ".onnx", "module:callable"):
        assert what in text


# ---- brake life one --plot: every title inside the figure ------------------------------------


def _record(n: int, profile: str, seed: int, worn: bool, alpha: float) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "profile": profile,
        "seed": seed,
        "flag": [i % 97 == 0 for i in range(n)],
        "rul_true": list(np.linspace(1.0, 0.0, n)),
        "rul_est": list(np.linspace(1.0, 0.01, n)),
        "life_landings": n if worn else None,
        "window_n": 12,
        "alpha": alpha,
        "z": [None, None, *rng.standard_normal(n - 2)],
        "z_critical": 4.89,
        "alternative": "two-sided",
        "onset_landing": 51 if profile == "faulty" else None,
    }


@pytest.fixture
def saved_titles(monkeypatch):
    """Every title and suptitle of each figure saved (``Figure.savefig``) that falls outside the
    figure at the resolution it was saved with (a ``bbox_inches="tight"`` save grows to fit)."""
    from matplotlib.figure import Figure

    save = Figure.savefig
    saved: list[list[tuple[str, tuple, tuple]]] = []

    def savefig(fig, *args, **kwargs):
        out = save(fig, *args, **kwargs)
        if kwargs.get("bbox_inches") != "tight":
            dpi = kwargs.get("dpi")
            was = fig.dpi
            fig.set_dpi(dpi if isinstance(dpi, (int, float)) else was)
            fig.canvas.draw()
            renderer = fig.canvas.get_renderer()
            titles = ("title", "_left_title", "_right_title")  # (an Axes' three titles)
            texts = [fig._suptitle] + [getattr(ax, t, None) for ax in fig.axes for t in titles]
            box = fig.bbox
            outside = []
            for t in texts:
                if t is None or not t.get_text():
                    continue
                e = t.get_window_extent(renderer)
                if e.x0 < box.x0 - 0.5 or e.y0 < box.y0 - 0.5 or e.x1 > box.x1 + 0.5 or e.y1 > box.y1 + 0.5:
                    outside.append((t.get_text(), e.bounds, box.bounds))
            fig.set_dpi(was)
            saved.append(outside)
        return out

    monkeypatch.setattr(Figure, "savefig", savefig)
    return saved


PROGPY_RC = {
    "font.size": 14,
    "axes.labelsize": "x-large",
    "legend.fontsize": "large",
    "figure.titlesize": "x-large",
    "lines.linewidth": 3,
    "lines.markersize": 8,
}
"""What importing ProgPy (monitor.prognostics, which every life's record uses) sets in matplotlib's
rcParams for the rest of the process (progpy/visualize/__init__.py)."""


@pytest.mark.parametrize("rc", [{}, PROGPY_RC], ids=["matplotlib-rc", "after-progpy"])
@pytest.mark.parametrize(
    "n, profile, seed, worn, alpha",
    [(1000, "faulty", 123456, False, 1e-6), (299, "nominal", 0, True, 1e-5), (157, "faulty", 3, True, 1e-5)],
    ids=["longest", "nominal", "faulty"],
)
def test_lifetime_plot_titles_fit_the_figure(tmp_path, saved_titles, rc, n, profile, seed, worn, alpha):
    import matplotlib

    from train.lives import plot_lifetime

    path = tmp_path / "life.png"
    with matplotlib.rc_context(rc):
        plot_lifetime(_record(n, profile, seed, worn, alpha), path, _record(303, "nominal", seed, True, alpha))
    assert path.read_bytes().startswith(b"\x89PNG")
    assert saved_titles == [[]], saved_titles


def test_fault_study_plot_titles_fit_the_figures_after_progpy(saved_titles):
    import matplotlib

    from train import fault_study

    kinds = ["sensor", "actuator", "brake"] * 4
    rows = [
        {"fault": f"fault_number_{i}", "class": c, "detection_rate": 0.5, "detection_delay": 3.0}
        for i, c in enumerate(kinds)
    ]
    roc = [
        {"window": n, "false_alarms_per_life": 0.1 * i, "accelerated_wear_detected_within_7": 0.9}
        for n in fault_study.WINDOWS
        for i in range(3)
    ]
    with matplotlib.rc_context(PROGPY_RC):
        pngs = fault_study._figures({"faults": rows, "roc": roc, "seeds": 100000})
    assert sorted(pngs) == ["faults.png", "roc.png"]
    assert saved_titles == [[], []], saved_titles


# ---- brake life: every field of its records is documented -----------------------------------


def _documented_fields() -> set[str]:
    text = (ROOT / "docs" / "monitor.md").read_text().splitlines()
    start = next(i for i, line in enumerate(text) if line.strip() == "#### Fields of a life record")
    names: set[str] = set()
    for line in text[start + 1 :]:
        if line.startswith("#"):
            break
        if line.startswith("| `"):
            names.update(re.findall(r"`([^`]+)`", line.split("|")[1]))
    return names


def test_every_field_of_the_life_records_is_documented(tmp_path, capsys):
    from train.cli.life import main
    from train.lives import run_lifetime_with_hums
    from train.montecarlo import _POLICY_KEYS, _SUMMARY_KEYS, LIFE_SCHEMA, POLICY_LIFE_SCHEMA, _mc_summary
    from train.policy_lifetime import run_policy_lifetime

    assert main(["one", "--no-progress", "--json", str(tmp_path / "one.json")]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    records = [
        json.loads((tmp_path / "one.json").read_text()),
        run_lifetime_with_hums("faulty", 0, max_landings=3),  # (a life with an onset: its own fields)
        run_policy_lifetime("pid-env", "faulty", 0, max_landings=2),  # (a --policy life's fields)
    ]
    mc = [_mc_summary("faulty", r) for r in records]
    fields = {
        "printed by brake life one": set(printed),
        "of the --json records": {k for r in records for k in r},
        "of the Monte Carlo lives": {k for r in mc for k in r} | set(LIFE_SCHEMA) | set(POLICY_LIFE_SCHEMA),
    }
    assert {"lock_events", "tire_replacements"} <= fields["printed by brake life one"]
    assert set(_SUMMARY_KEYS) | set(_POLICY_KEYS) <= fields["of the Monte Carlo lives"]
    documented = _documented_fields()
    for what, keys in fields.items():
        assert keys <= documented, f"fields {what} missing from docs/monitor.md: {sorted(keys - documented)}"
    stale = documented - set().union(*fields.values())
    assert not stale, f"docs/monitor.md documents fields no record has: {sorted(stale)}"
