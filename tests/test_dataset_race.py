"""Two runs writing one dataset name: the existence check holds at the move, a second writer is
refused at once, and the work folders that killed runs leave behind are cleaned up."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

minari = pytest.importorskip("minari")
pytest.importorskip("pyarrow")

from test_dataset import _cli  # noqa: E402  (brake dataset in this process)


def _args(root: Path, name: str, seed: int = 1, landings: int = 2) -> list[str]:
    return ["--landings", str(landings), "--n-envs", "2", "--seed", str(seed), "--out", name,
            "--root", str(root), "--no-progress"]  # fmt: skip


def _marker(root: Path, name: str) -> str:
    return (root / name / "data" / "metadata.json").read_text()


def test_a_second_writer_of_the_same_name_is_refused_at_once(tmp_path):
    from brake_env.files import log_lock

    target = tmp_path / "brake" / "race-v0"
    target.parent.mkdir(parents=True)
    with log_lock(target.parent / ".race-v0"):  # (another run holds the dataset's lock)
        rc, _, err = _cli(*_args(tmp_path, "brake/race-v0"))
        assert rc == 2
        assert len(err.strip().splitlines()) == 1, err
        assert "being written by another run" in err and f"pid {os.getpid()}" in err
        assert not target.exists()
        # --overwrite does not pass a live writer either
        rc, _, err = _cli(*_args(tmp_path, "brake/race-v0"), "--overwrite")
        assert rc == 2 and "being written by another run" in err
    rc, out, err = _cli(*_args(tmp_path, "brake/race-v0"))
    assert rc == 0, err


def test_a_dataset_that_appears_during_the_flight_is_not_replaced(tmp_path, monkeypatch):
    """The race of two runs (or a run and another program): the check holds at the move."""
    import train.dataset as D

    rc, _, err = _cli(*_args(tmp_path, "brake/first-v0", seed=5))
    assert rc == 0, err
    first = _marker(tmp_path, "brake/first-v0")
    real = D.fly_landings

    def racing(*a, **k):  # the other run finishes (its dataset moves in) while this one flies
        yield from real(*a, **k)
        os.rename(tmp_path / "brake" / "first-v0", tmp_path / "brake" / "race-v0")

    monkeypatch.setattr(D, "fly_landings", racing)
    rc, _, err = _cli(*_args(tmp_path, "brake/race-v0", seed=2))
    assert rc == 2 and len(err.strip().splitlines()) == 1, err
    assert "appeared" in err and "--overwrite" in err
    assert _marker(tmp_path, "brake/race-v0") == first  # the other run's dataset is kept, untouched
    assert not [p for p in (tmp_path / "brake").iterdir() if p.name.endswith((".tmp", ".old"))]


def test_killed_runs_work_folders_are_cleaned_and_an_interrupted_swap_undone(tmp_path):
    rc, _, err = _cli(*_args(tmp_path, "brake/a-v0"))
    assert rc == 0, err
    ns = tmp_path / "brake"
    kept = _marker(tmp_path, "brake/a-v0")
    # a run of another name killed mid-flight (its tmp folder, 44 MB in the report), one of this name,
    # and a run of a third name killed inside its swap (its old dataset moved aside, the new not yet in)
    for stale in (".other-v0.x1y2_z.tmp", ".a-v0.q9w8.tmp"):
        (ns / stale / "data").mkdir(parents=True)
        (ns / stale / "data" / "blob").write_bytes(b"x" * 1000)
    os.rename(ns / "a-v0", ns / ".c-v0.4242.old")
    rc, _, err = _cli(*_args(tmp_path, "brake/b-v0"))
    assert rc == 0, err
    left = sorted(p.name for p in ns.iterdir())
    assert not [n for n in left if n.endswith((".tmp", ".old"))], left
    assert _marker(tmp_path, "brake/c-v0") == kept  # put back, never removed


def test_a_live_runs_work_folder_is_left_alone(tmp_path):
    from brake_env.files import log_lock

    ns = tmp_path / "brake"
    live = ns / ".live-v0.abc.tmp"
    live.mkdir(parents=True)
    with log_lock(ns / ".live-v0"):
        rc, _, err = _cli(*_args(tmp_path, "brake/d-v0"))
        assert rc == 0, err
        assert live.is_dir()


@pytest.mark.slow
def test_two_processes_race_to_one_name(tmp_path):
    """The report's race: two ``brake dataset`` processes to one name, no --overwrite: one dataset
    lands, the other run exits 2 with one line; no work folder is left."""
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    cmd = [sys.executable, "-m", "train.cli", "dataset", "--policy", "pid"]
    a = subprocess.Popen([*cmd, *_args(tmp_path, "brake/race-v0", 1, 40)], env=env, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen([*cmd, *_args(tmp_path, "brake/race-v0", 2, 4)], env=env, stderr=subprocess.PIPE, text=True)
    (_, ea), (_, eb) = a.communicate(timeout=300), b.communicate(timeout=300)
    assert sorted([a.returncode, b.returncode]) == [0, 2], (ea, eb)
    loser = ea if a.returncode == 2 else eb
    assert len(loser.strip().splitlines()) == 1, loser
    assert "race-v0" in loser
    assert not [p for p in (tmp_path / "brake").iterdir() if p.name.endswith((".tmp", ".old"))]
