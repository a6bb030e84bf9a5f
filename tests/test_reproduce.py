"""Every ``--check`` compares numbers to a stated relative tolerance, not bit for bit (issue 21, item 17).

Another machine's CPU and BLAS round linear algebra and reductions differently in the last bits:
a shipped file that differs from a fresh fit by a few ulps is reproduced; one that differs by more
than the tolerance is not, and the message names the field with both values.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from brake_env.reproduce import FIT_RTOL, ITERATIVE_RTOL, compare, relative_difference
from train.outputs import write_or_check_fit

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted([*(ROOT / "monitor" / "data").glob("*.json"), *(ROOT / "brake_env" / "data").glob("*.json")])


def _map_floats(doc, fn):
    if isinstance(doc, dict):
        return {k: _map_floats(v, fn) for k, v in doc.items()}
    if isinstance(doc, list):
        return [_map_floats(v, fn) for v in doc]
    return fn(doc) if isinstance(doc, float) else doc


def _ulps(x: float, n: int) -> float:
    for _ in range(n):
        x = float(np.nextafter(x, math.inf))
    return x


def _floats(doc, path=""):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _floats(v, f"{path}.{k}" if path else k)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _floats(v, f"{path}[{i}]")
    elif isinstance(doc, float) and doc != 0.0 and math.isfinite(doc):
        yield path


def _set(doc, path: str, fn):
    """``doc`` with the float at ``path`` (``a.b[2].c``) replaced by ``fn(value)``."""
    doc = json.loads(json.dumps(doc))
    parts = [p for chunk in path.split(".") for p in chunk.replace("]", "").split("[")]
    node = doc
    for p in parts[:-1]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    last = int(parts[-1]) if isinstance(node, list) else parts[-1]
    node[last] = fn(node[last])
    return doc


def test_the_issue_example_is_reproduced(tmp_path, capsys):
    """c0 0.0029169863772604493 shipped vs 0.0029169863772603275 fresh (another 2-core machine)."""
    path = tmp_path / "prognostics.json"
    shutil.copy(ROOT / "monitor" / "data" / "prognostics.json", path)
    doc = json.loads(path.read_text())
    assert doc["params"]["c0"] == 0.0029169863772604493
    fresh = _set(doc, "params.c0", lambda _: 0.0029169863772603275)
    fresh = _set(fresh, "params.c1", lambda v: _ulps(v, 3))
    fresh = _set(fresh, "params.sigma_mu", lambda v: _ulps(v, 5))
    assert write_or_check_fit(fresh, path, True, "prognostics calibration", "") == 0
    out = capsys.readouterr().out
    assert "prognostics calibration reproduced" in out and "1e-9" in out
    assert path.read_text() == (ROOT / "monitor" / "data" / "prognostics.json").read_text()  # --check writes nothing


@pytest.mark.parametrize("shipped", SHIPPED, ids=[p.name for p in SHIPPED])
def test_every_shipped_file_perturbed_in_the_last_bits_is_reproduced(shipped, tmp_path, capsys):
    doc = json.loads(shipped.read_text())
    fresh = _map_floats(doc, lambda v: _ulps(v, 8) if math.isfinite(v) else v)
    assert compare(doc, fresh, FIT_RTOL).ok
    assert compare(doc, fresh, FIT_RTOL).worst > 0  # (not bit for bit)
    path = tmp_path / shipped.name
    shutil.copy(shipped, path)
    assert write_or_check_fit(fresh, path, True, shipped.stem, "") == 0


@pytest.mark.parametrize("shipped", SHIPPED, ids=[p.name for p in SHIPPED])
@pytest.mark.parametrize("factor", [1 + 1e-7, 1 - 3e-9, 1.5])
def test_a_number_beyond_the_tolerance_fails_naming_the_field(shipped, factor, tmp_path, capsys):
    doc = json.loads(shipped.read_text())
    fields = list(_floats(doc))
    field = fields[len(fields) // 2]
    fresh = _set(doc, field, lambda v: v * factor)
    path = tmp_path / shipped.name
    shutil.copy(shipped, path)
    assert write_or_check_fit(fresh, path, True, shipped.stem, "") == 1
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith(field + ":"))
    want_shipped = _set(doc, field, lambda v: v)  # (the value itself)
    node = want_shipped
    for p in [p for chunk in field.split(".") for p in chunk.replace("]", "").split("[")]:
        node = node[int(p)] if isinstance(node, list) else node[p]
    assert f"shipped {node!r}" in line and f"fresh {node * factor!r}" in line
    assert "relative difference" in line and f"{abs(factor - 1) / max(1, factor):.2e}"[:3] in line
    assert str(path) in out


@pytest.mark.parametrize(
    "change",
    [
        lambda d: {**d, "fit_seeds": [1000, 1013]},  # an integer
        lambda d: {**d, "extra": 1.0},  # a key only on one side
        lambda d: {k: v for k, v in d.items() if k != "n_fitted"},
        lambda d: {**d, "n_fitted": [12]},  # a list's length
        lambda d: {**d, "params": {**d["params"], "c0": "0.0029169863772604493"}},  # a string for a number
        lambda d: {**d, "params": {**d["params"], "c0": None}},
        lambda d: {**d, "params": {**d["params"], "c0": float("nan")}},
        lambda d: {**d, "params": {**d["params"], "lag": True}},
    ],
)
def test_structure_strings_and_integers_still_match_exactly(change, tmp_path, capsys):
    path = tmp_path / "prognostics.json"
    shutil.copy(ROOT / "monitor" / "data" / "prognostics.json", path)
    doc = json.loads(path.read_text())
    assert write_or_check_fit(change(doc), path, True, "prognostics calibration", "") == 1
    assert "differs from a fresh fit" in capsys.readouterr().out


def test_relative_difference_and_special_values():
    assert relative_difference(0.0, 0.0) == 0.0 and relative_difference(-0.0, 0.0) == 0.0
    assert relative_difference(1.0, _ulps(1.0, 1)) == pytest.approx(2.2e-16, rel=0.01)
    assert relative_difference(math.inf, math.inf) == 0.0 and relative_difference(1.0, math.inf) == math.inf
    assert compare({"a": [float("nan")]}, {"a": [float("nan")]}).ok
    assert not compare({"a": 1.0}, {"a": float("nan")}).ok
    assert compare({"a": 2}, {"a": 2.0 + 1e-15}).ok  # a float on one side: numbers
    assert not compare({"n": 2}, {"n": 3}, rtol=1.0).ok  # two integers must be equal whatever the tolerance
    with pytest.raises(ValueError, match="rtol"):
        compare({}, {}, rtol=-1)


def test_brake_calibrate_check_is_tolerant_and_names_the_field(tmp_path, capsys, monkeypatch):
    """brake-calibrate [--task] --check (its computation replaced by the shipped file, perturbed)."""
    from baselines import calibrate

    for task, name, field in ((False, "calibration.json", "gamma_f"),
                              (True, "task.json", "tire_energy_per_landing_J")):  # fmt: skip
        doc = json.loads((ROOT / "brake_env" / "data" / name).read_text())
        for factor, code in ((None, 0), (1 + 1e-6, 1)):
            if factor is None:
                fresh = _map_floats(doc, lambda v: _ulps(v, 4))
            else:
                fresh = _set(doc, field, lambda v, _k=factor: v * _k)
            monkeypatch.setattr(calibrate, "compute_task" if task else "compute", lambda *a, _f=fresh, **k: _f)
            assert calibrate.main(["--check", *(["--task"] if task else [])]) == code
            out = capsys.readouterr().out
            if code:
                assert f"{field}: shipped {doc[field]!r}, fresh {doc[field] * factor!r}" in out
            else:
                assert "reproduced" in out


def test_brake_characterize_check_is_tolerant(monkeypatch, capsys):
    from monitor.gmm import NominalWearModel
    from train.fit import characterize

    shipped = NominalWearModel.load()
    for scale, code in ((1 + 4e-16, 0), (1 + 1e-8, 0), (1 + 1e-5, 1)):
        m = NominalWearModel(shipped.weights, shipped.means * scale, shipped.covariances, shipped.meta)
        monkeypatch.setattr(characterize, "characterize", lambda *a, _m=m: _m)
        assert characterize.main(["--check"]) == code
        out = capsys.readouterr().out
        assert ("means[0][0]" in out) == bool(code) and "1e-6" in out
    assert characterize.CHECK_RTOL == ITERATIVE_RTOL


def test_adaptive_tune_check_accepts_a_tie_in_the_last_bits():
    from train.fit.adaptive import shipped_is_best

    shipped = {"step": 0.01, "window": 0.5, "lock_margin": 0.1}
    other = {"step": 0.02, "window": 0.5, "lock_margin": 0.1}
    s = 0.9123456789
    assert shipped_is_best([{"settings": shipped, "score": s}, {"settings": other, "score": 1.0}], shipped)[0]
    ok, why = shipped_is_best([{"settings": other, "score": s}, {"settings": shipped, "score": _ulps(s, 3)}], shipped)
    assert ok and "tie" in why
    ok, why = shipped_is_best([{"settings": other, "score": s}, {"settings": shipped, "score": s * 1.001}], shipped)
    assert not ok and "NOT" in why and "relative difference" in why


@pytest.mark.parametrize(
    "module",
    [
        "baselines.calibrate",
        "train.fit.characterize",
        "train.fit.sensors",
        "train.fit.prognostics",
        "train.fit.adaptive",
    ],  # fmt: skip
)
def test_every_check_states_its_tolerance_in_the_help(module, capsys):
    import importlib

    mod = importlib.import_module(module)
    with pytest.raises(SystemExit):
        mod.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--check" in text and "relative tolerance of 1e-" in text
