"""The Ray backend (train.backends, train.sweeps, examples/rllib_ppo.py) on a local Ray instance:
the same lives, evaluations and models as the local backend, resumable sweeps, and RLlib's PPO."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
pytestmark = pytest.mark.ray

from exclusive import exclusive  # noqa: E402

from train import backends  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def local_ray():
    with exclusive("ray"):  # (one local Ray instance at a time across the xdist workers)
        backends.ray_init(None, 2)
        yield ray
        ray.shutdown()


def test_imap_unordered_gives_the_same_results_on_both_backends(local_ray):
    assert backends.pool_context() == "forkserver"  # no fork with Ray's gRPC threads running
    items = list(range(-5, 20))  # (abs: a function the Ray workers can import, unlike this module's)
    want = sorted(abs(x) for x in items)
    assert sorted(backends.imap_unordered(abs, items, "local", processes=2)) == want
    assert sorted(backends.imap_unordered(abs, items, "ray", chunk=3)) == want
    assert list(backends.imap_unordered(abs, [], "ray")) == []
    it = backends.imap_unordered(abs, items, "ray", chunk=1)
    next(it)
    it.close()  # stopping early submits no more tasks, without error
    with pytest.raises(ValueError, match="backend must be one of"):
        list(backends.imap_unordered(abs, items, "dask"))
    assert backends.default_chunk(1000, 2) == 16 and backends.default_chunk(10, 4) == 1


def test_speed_ray_row_flies_the_same_lives_on_both_backends(local_ray):
    from train.speed import bench_ray

    (fig,) = bench_ray(quick=True)  # (on the running instance, which it leaves up)
    assert fig.unit == "lives/s" and fig.value > 0 and fig.reference_value > 0
    assert "identical lives" in fig.note and local_ray.is_initialized()


def _strip(life: dict) -> dict:
    return {k: v for k, v in life.items() if k != "elapsed_s"}  # wall time of the life


def test_monte_carlo_on_ray_equals_local(local_ray, tmp_path):
    from train.montecarlo import monte_carlo

    a = monte_carlo(1, processes=2, progress=False)
    log = tmp_path / "mc.lives.jsonl"
    b = monte_carlo(1, processes=2, progress=False, backend="ray", log=log)
    assert [_strip(x) for x in a["lives"]] == [_strip(x) for x in b["lives"]]
    assert a["stats"] == b["stats"] and b["backend"] == "ray"
    # the lives streamed into the log as they finished; a resume on Ray runs nothing again
    assert len(log.read_text().splitlines()) == 1 + len(b["lives"])
    c = monte_carlo(1, progress=False, backend="ray", log=log, resume=True)
    assert c["lives"] == b["lives"]


def test_benchmark_on_ray_trains_seeds_as_tune_trials_and_gives_the_local_numbers(local_ray, tmp_path):
    from train.protocol import run_benchmark

    kw = dict(episodes=1, wear=(0.0,), timesteps=1024, lifetime_landings=2, reps=100, pi_reps=20,
              scenarios="light/dry_asphalt,medium_a/wet_concrete", log=lambda m: None)  # fmt: skip
    a = run_benchmark("ppo_direct", 2, tmp_path / "local", **kw)
    b = run_benchmark("ppo_direct", 2, tmp_path / "ray", backend="ray", **kw)
    for name in ("records.jsonl", "pid_records.jsonl", "lifetimes.jsonl"):
        rows = [[json.loads(x) for x in (tmp_path / d / name).read_text().splitlines()[1:]] for d in ("local", "ray")]
        assert sorted(rows[0], key=lambda r: r["seed"]) == sorted(rows[1], key=lambda r: r["seed"]), name
    same = [json.dumps(d[k], sort_keys=True) for d in (a, b) for k in ("aggregate", "families", "lifetimes")]
    assert same[:3] == same[3:]  # (as JSON text: NaN aggregates compare equal)
    for s in (0, 1):  # the Tune trials' checkpoints became the seed folders
        assert {p.name for p in (tmp_path / "ray" / f"seed{s}").iterdir()} >= {"model.zip", "model.json"}


def test_sweep_is_reproducible_resumable_and_scored_on_validation_landings(local_ray, tmp_path):
    from train.sweeps import VALIDATION_SEED_BASE, parse_param, sample_trials, sweep

    space = dict(parse_param(p) for p in ("learning_rate=loguniform:1e-4:1e-3", "n_epochs=choice:2,3"))
    assert sample_trials(space, 3, 7) == sample_trials(space, 3, 7) != sample_trials(space, 3, 8)
    for t in sample_trials(space, 20, 0):
        assert 1e-4 <= t["learning_rate"] <= 1e-3 and t["n_epochs"] in (2, 3)
    assert VALIDATION_SEED_BASE > 100_000 + 100 * 100  # disjoint from the benchmark's evaluation seeds
    doc = sweep("ppo_slip", space, 2, tmp_path, timesteps=512, landings=2, log=lambda m: None)
    assert [t["trial"] for t in sorted(doc["trials"], key=lambda t: t["trial"])] == [0, 1]
    assert doc["trials"][0]["val_return"] >= doc["trials"][1]["val_return"]
    assert (tmp_path / "trial0" / "model.zip").is_file() and (tmp_path / "sweep.md").is_file()
    log = (tmp_path / "trials.jsonl").read_text()
    again = sweep("ppo_slip", space, 2, tmp_path, timesteps=512, landings=2, log=lambda m: None)
    assert (tmp_path / "trials.jsonl").read_text() == log  # nothing trained again
    assert again["trials"] == doc["trials"]


@pytest.mark.parametrize(
    "text",
    ["lr", "lr=loguniform:0:1", "lr=uniform:2:1", "lr=int:1.5:3", "lr=normal:0:1", "lr=choice:", "1x=uniform:0:1"],
)
def test_bad_sweep_parameters_are_clear_errors(text):
    from train.sweeps import parse_param

    with pytest.raises(ValueError, match="bad --param"):
        parse_param(text)


def test_backend_options_are_checked_before_any_work(tmp_path, capsys):
    from life_cli import life_main as life_main

    from train.cli.benchmark import main as bench_main
    from train.cli.faults import main as faults_main

    for main, argv, msg in (
        (life_main, ["--address", "auto", "--monte-carlo", "1"], "--address needs --backend ray"),
        (life_main, ["--backend", "ray"], "unrecognized arguments: --backend"),  # (brake life one: one life here)
        (bench_main, ["--agent", "pid", "--storage", "/x", "--out", str(tmp_path / "b")], "--storage needs"),
        (faults_main, ["--address", "auto", "--seeds", "1", "--out", str(tmp_path / "f")], "--address needs"),
    ):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2 and msg in capsys.readouterr().err
    assert not (tmp_path / "b").exists() and not (tmp_path / "f").exists()


def test_rllib_example_registers_the_env_and_trains_ppo_on_the_new_api_stack(local_ray, capsys):
    mod = runpy.run_path(str(ROOT / "examples" / "rllib_ppo.py"))
    assert mod["main"](["--iterations", "2", "--batch", "400"]) == 0
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith("{")]
    assert [r["iteration"] for r in rows] == [1, 2] and rows[-1]["env_steps"] == 800
    env = mod["env_creator"]({"split": "v1-unseen-runways"})
    assert env.unwrapped.spec.id == "brake_env/AircraftBrake-v1"
    env.close()
    assert ray.is_initialized()  # the example used the caller's Ray and left it running
