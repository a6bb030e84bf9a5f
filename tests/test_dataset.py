"""``brake dataset`` (Minari datasets of a controller's landings) and the env's info structure."""

from __future__ import annotations

import contextlib
import io
import sys

import gymnasium as gym
import numpy as np
import pytest

import brake_env  # noqa: F401  (registers the envs)
from brake_env.params import SCENARIOS

minari = pytest.importorskip("minari")
pytest.importorskip("pyarrow")

N_LANDINGS, N_ENVS, SEED = 6, 4, 3
TEST_NAMES = {s.name for s in SCENARIOS}


def _cli(*argv: str) -> tuple[int, str, str]:
    from train.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(["dataset", *argv])
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def _make(root, name, *extra: str) -> None:
    rc, out, err = _cli("--policy", "pid", "--landings", str(N_LANDINGS), "--n-envs", str(N_ENVS), "--seed",
                        str(SEED), "--out", name, "--root", str(root), "--no-progress", *extra)  # fmt: skip
    assert rc == 0, err
    assert name in out


@pytest.fixture(scope="module")
def pid_root(tmp_path_factory):
    """A 6-landing PID dataset ``brake/pid-v0`` (4 brake campaigns, seeds 3..6) and its twin of
    the same arguments, ``brake/twin-v0``, in one datasets folder."""
    root = tmp_path_factory.mktemp("minari")
    _make(root, "brake/pid-v0")
    _make(root, "brake/twin-v0")
    return root


@pytest.fixture
def pid_ds(pid_root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(pid_root))
    return minari.load_dataset("brake/pid-v0")


def _meta(ds, ids=None):
    return list(ds.storage.get_episode_metadata(range(ds.total_episodes) if ids is None else ids))


def test_load_dataset_round_trip(pid_ds):
    ds = pid_ds
    assert ds.total_episodes == N_LANDINGS
    eps = list(ds.iterate_episodes())
    assert ds.total_steps == sum(len(e.rewards) for e in eps)
    assert ds.spec.env_spec.id == "brake_env/AircraftBrake-v1"
    assert ds.spec.env_spec.kwargs == {"version": 1, "split": "v1"}
    brake = ds.storage.metadata["brake"]
    assert brake["policy"] == "pid" and brake["seed"] == SEED and brake["split"] == "v1"
    assert brake["kit_version"] == brake_env.__version__ and not brake["include_test"]
    assert brake["n_envs"] == N_ENVS and brake["landings"] == N_LANDINGS
    for e, m in zip(eps, _meta(ds), strict=True):
        T = len(e.rewards)
        assert e.observations.shape == (T + 1, 20) and e.observations.dtype == np.float32
        assert e.actions.shape == (T, 1) and np.all(np.abs(e.actions) <= 1.0)
        assert not e.terminations[:-1].any() and not e.truncations[:-1].any()
        assert e.terminations[-1] != e.truncations[-1]
        land = m["landing"]
        assert m["return"] == land["return"] == pytest.approx(float(e.rewards.sum()), abs=1e-9)
        assert m["sub_env"] == e.id % N_ENVS and m["campaign_landing"] == e.id // N_ENVS
        assert m["campaign_seed"] == SEED + m["sub_env"]
        assert land["landing"] == m["campaign_landing"] + 1  # (a new brake at each campaign's seeded reset)
        assert m["brake_state"]["landings"] == land["landing"]
        assert m["brake_state"]["gamma"] == pytest.approx(land["cumulative_gamma"])
        assert {"tire_wear", "faults", "profile"} <= set(m["brake_state"])
        assert m.get("seed") == (SEED + m["sub_env"] if m["campaign_landing"] == 0 else None)
    # the env comes back from the dataset's env_spec
    env = ds.recover_environment()
    assert env.unwrapped.version == 1 and env.unwrapped.split.name == "v1"
    env.close()


def test_episodes_replay_in_the_single_env(pid_ds):
    """Re-fly the campaigns in the single env with the PID: the same actions, observations, returns."""
    from baselines import PIDPolicy

    ds = pid_ds
    meta = _meta(ds)
    for sub in (0, 1):  # two campaigns, each with its two landings (the second on the worn brake)
        env = gym.make("brake_env/AircraftBrake-v1")
        pid = PIDPolicy()
        for k, j in enumerate(range(sub, N_LANDINGS, N_ENVS)):
            ep = next(iter(ds.iterate_episodes([j])))
            o, info = env.reset(seed=SEED + sub) if k == 0 else env.reset()
            assert info["scenario"] == meta[j]["scenario"]
            pid.reset()
            obs, acts, rews, ret = [o], [], [], 0.0
            while True:
                a = pid(o)
                o, r, te, tr, info = env.step(a)
                obs.append(o)
                acts.append(a)
                rews.append(r)
                ret += r
                if te or tr:
                    break
            assert np.array_equal(np.stack(acts), ep.actions)
            assert np.array_equal(np.stack(obs), ep.observations)
            assert np.array_equal(np.array(rews), ep.rewards)
            assert ret == meta[j]["return"] == meta[j]["landing"]["return"]
            assert info["landing"]["stopping_distance_m"] == meta[j]["landing"]["stopping_distance_m"]
        env.close()


def test_replay_landing_flies_the_recorded_actions_and_policy(pid_ds):
    from train.dataset import replay_landing

    ep = next(iter(pid_ds.iterate_episodes([5])))  # sub-env 1's second landing
    for actions in (True, False):
        r = replay_landing(pid_ds, 5, actions=actions)
        assert r["return"] == _meta(pid_ds, [5])[0]["return"]
        assert np.array_equal(r["actions"], ep.actions) and np.array_equal(r["observations"], ep.observations)


def test_same_seed_same_dataset(pid_root, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(pid_root))
    a, b = minari.load_dataset("brake/pid-v0"), minari.load_dataset("brake/twin-v0")
    for ea, eb in zip(a.iterate_episodes(), b.iterate_episodes(), strict=True):
        for f in ("observations", "actions", "rewards", "terminations", "truncations"):
            assert np.array_equal(getattr(ea, f), getattr(eb, f)), f
    assert _meta(a) == _meta(b)
    ma, mb = dict(a.storage.metadata), dict(b.storage.metadata)
    assert {k: v for k, v in ma.items() if k != "dataset_id"} == {k: v for k, v in mb.items() if k != "dataset_id"}


def test_existing_dataset_is_refused_then_overwritten(pid_root, tmp_path, monkeypatch):
    import shutil

    root = tmp_path / "root"
    shutil.copytree(pid_root / "brake", root / "brake")
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    rc, _, err = _cli("--landings", "2", "--n-envs", "2", "--out", "brake/pid-v0", "--root", str(root), "--no-progress")
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "already exists" in err and "--overwrite" in err
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before  # nothing touched
    rc, _, err = _cli("--landings", "2", "--n-envs", "2", "--seed", "9", "--out", "brake/pid-v0", "--root", str(root),
                      "--no-progress", "--overwrite")  # fmt: skip
    assert rc == 0, err
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset("brake/pid-v0")
    assert ds.total_episodes == 2 and ds.storage.metadata["brake"]["seed"] == 9
    assert [p.name for p in (root / "brake").iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_a_failed_overwrite_keeps_the_old_dataset(pid_root, tmp_path, monkeypatch):
    import shutil

    from train.dataset import write_dataset

    root = tmp_path / "root"
    shutil.copytree(pid_root / "brake", root / "brake")
    before = {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}

    def nan_policy(obs):  # (fails a few steps into the first landing)
        return np.full((len(obs), 1), np.nan, np.float32)

    with pytest.raises(ValueError, match="finite"):
        write_dataset("brake/pid-v0", nan_policy, landings=2, n_envs=2, root=root, overwrite=True)
    assert {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--policy", "no_such_policy", "--out", "brake/x-v0"], ["unknown policy", "no_such_policy"]),
        (["--landings", "0", "--out", "brake/x-v0"], ["--landings", "expected an integer >= 1"]),
        (["--landings", "-3", "--out", "brake/x-v0"], ["--landings"]),
        (["--n-envs", "0", "--out", "brake/x-v0"], ["--n-envs"]),
        (["--out", "no version"], ["not a Minari dataset id", "brake/pid-v0"]),
        (["--split", "paper32", "--out", "brake/x-v0"], ["paper32", "--include-test"]),
    ],
)
def test_bad_input_is_one_line(argv, words, tmp_path):
    rc, out, err = _cli(*argv, "--root", str(tmp_path), "--no-progress")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert list(tmp_path.iterdir()) == []  # nothing written


def test_library_checks():
    from train.dataset import fly_landings, write_dataset

    for kw in ({"landings": 0}, {"landings": 2.5}, {"n_envs": 0}, {"seed": -1}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            next(fly_landings("pid", **{"landings": 1, **kw}))
    with pytest.raises(ValueError, match="landings"):
        write_dataset("brake/x-v0", "pid", landings=True)


def test_test_scenarios_kept_out_unless_asked():
    """Count the scenarios the landings reset to: none of the 32 test scenarios, no held-out family;
    with include_test about half of them are test scenarios (held-out ones included)."""
    from train.dataset import fly_landings

    lands = list(fly_landings("pid", 8, seed=0, n_envs=8, split="v1-unseen-runways"))
    fams = {x.summary["family"] for x in lands}
    assert not {x.summary["scenario"] for x in lands} & TEST_NAMES
    assert not fams & {"wet_cobblestone", "snow"} and len(fams) > 2
    assert not any(x.test_scenario for x in lands)
    mixed = list(fly_landings("pid", 8, seed=0, n_envs=8, include_test=True))
    test = [x for x in mixed if x.summary["scenario"] in TEST_NAMES]
    assert 0 < len(test) < 8 and all(x.test_scenario for x in test)
    assert sum(x.test_scenario for x in mixed) == len(test)
    assert all(x.scenario_option == x.summary["scenario"] for x in test)
    pool = list(fly_landings("pid", 3, seed=0, n_envs=3, split="paper32", include_test=True))
    assert all(x.test_scenario and x.summary["scenario"] in TEST_NAMES for x in pool)


def test_test_scenario_landings_replay(tmp_path, monkeypatch):
    from train.dataset import replay_landing, write_dataset

    write_dataset("mixed-v0", "pid", landings=6, seed=0, n_envs=2, include_test=True, root=tmp_path)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    ds = minari.load_dataset("mixed-v0")
    meta = _meta(ds)
    assert ds.storage.metadata["brake"]["include_test"] and any(m["scenario_option"] for m in meta)
    j = max(i for i, m in enumerate(meta) if m["scenario_option"])  # (its campaign's earlier landings too)
    r = replay_landing(ds, j, actions=False)
    ep = next(iter(ds.iterate_episodes([j])))
    assert r["return"] == meta[j]["return"] and np.array_equal(r["observations"], ep.observations)


def test_a_policy_of_one_landing_at_a_time_runs_in_lockstep(tmp_path, monkeypatch):
    """pid-adaptive (Python, one copy per sub-env) through the single envs; the replay re-flies it.
    (A relative root, too: Minari's storage joined relative paths twice.)"""
    from train.dataset import replay_landing, write_dataset

    monkeypatch.chdir(tmp_path)
    res = write_dataset("adaptive-v0", "pid-adaptive", landings=3, seed=1, n_envs=2, root=".")
    assert res["episodes"] == 3 and res["path"] == str(tmp_path / "adaptive-v0")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    ds = minari.load_dataset("adaptive-v0")
    ep = next(iter(ds.iterate_episodes([2])))
    r = replay_landing(ds, 2, actions=False)
    assert r["return"] == _meta(ds, [2])[0]["return"] and np.array_equal(r["actions"], ep.actions)


# ---- the env's info structure ----------------------------------------------------------------
KEYS = {"scenario", "landing_number", "brake_replaced", "tire_replaced", "end_reason", "cost"}


@pytest.mark.parametrize("version", [0, 1])
def test_reset_and_step_info_share_their_keys(version):
    env = brake_env.AircraftBrakeEnv(version=version, scenario="light/dry_asphalt")
    _, info = env.reset(seed=0)
    assert KEYS <= set(info) and info["end_reason"] == "running" and info["landing_number"] == 1
    while True:
        _, _, te, tr, step = env.step(np.ones(1, np.float32) * 0.2)
        assert KEYS <= set(step) and step["scenario"] == info["scenario"] and step["landing_number"] == 1
        assert not step["brake_replaced"] and not step["tire_replaced"]
        if te or tr:
            break
        assert set(step) == KEYS  # (a running step: the landing's keys only)
    assert {"landing", "brake_state", "true_state"} <= set(step) and step["end_reason"] != "running"
    _, info2 = env.reset()
    assert info2["landing_number"] == 2 and "end_reason" in info2


def test_fixed_info_is_the_same_structure_everywhere():
    env = gym.make("brake_env/AircraftBrake-v1", fixed_info=True, scenario="light/dry_asphalt")
    _, info = env.reset(seed=0, options={"faults": "pressure_bias:bias=1e4"})
    keys = KEYS | {"true_state"}
    ts = set(info["true_state"])
    assert set(info) == keys
    for _ in range(2):
        while True:
            _, _, te, tr, step = env.step(env.action_space.sample())
            assert set(step) == keys and set(step["true_state"]) == ts
            if te or tr:
                break
        _, info = env.reset()  # (a landing cut short would not add a key either)
        assert set(info) == keys
    env.step(env.action_space.sample())
    _, info = env.reset()
    assert set(info) == keys


def test_data_collector_records_infos(tmp_path):
    """Minari's DataCollector(record_infos=True) on the env (fixed_info=True), two landings; in a
    child process: the DataCollector imports jax, and a pytest worker that later starts a local Ray
    instance beside jax crashes."""
    import subprocess
    import textwrap

    from tests.subproc import child_env

    pytest.importorskip("jax")  # (Minari's DataCollector needs it: minari[create])
    code = textwrap.dedent(f"""
        import gymnasium as gym, minari, numpy as np
        import brake_env  # noqa: F401
        KEYS = {sorted(KEYS)!r}
        env = minari.DataCollector(
            gym.make("brake_env/AircraftBrake-v1", fixed_info=True, scenario="light/dry_asphalt"),
            record_infos=True, data_format="arrow")
        steps = []
        env.reset(seed=0)
        for _ in range(2):
            n = 0
            while True:
                _, _, te, tr, _ = env.step(np.full(1, 0.3, np.float32))
                n += 1
                if te or tr:
                    break
            steps.append(n)
            env.reset()
        env.create_dataset("brake/collected-v0", algorithm_name="constant", author="kit", author_email="-",
                           code_permalink="-", description="two landings")
        env.close()
        ds = minari.load_dataset("brake/collected-v0")
        assert ds.total_episodes == 2 and [len(e.rewards) for e in ds.iterate_episodes()] == steps
        ep = next(iter(ds.iterate_episodes([0])))
        assert set(ep.infos) == set(KEYS) | {{"true_state"}}, sorted(ep.infos)
        assert len(ep.infos["end_reason"]) == steps[0] + 1 and ep.infos["end_reason"][0] == "running"
        assert ep.infos["end_reason"][-1] in ("stopped", "locked")
        import json
        assert json.loads(json.dumps(ds.spec.env_spec.kwargs))["fixed_info"] is True
    """)
    env = child_env(MINARI_DATASETS_PATH=str(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]


def test_an_action_mode_policy_records_its_wrapped_env(tmp_path, monkeypatch):
    """A slip-mode policy (a stateless batch callable) flies its wrapped env; Minari's env_spec
    names the wrapper, so recover_environment() rebuilds the env of the dataset's observations."""
    from train.dataset import replay_landing, write_dataset

    class SlipReference:
        action_mode = "slip"

        def __call__(self, obs):
            return np.full((len(obs), 1), -0.5, np.float32)

    write_dataset("slip-v0", SlipReference(), landings=2, n_envs=2, seed=4, root=tmp_path)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    ds = minari.load_dataset("slip-v0")
    assert ds.storage.metadata["brake"]["action_mode"] == "slip"
    env = ds.recover_environment()
    assert "SlipReferenceWrapper" in str(env) and env.observation_space == ds.observation_space
    ep = next(iter(ds.iterate_episodes([1])))
    o, _ = env.reset(seed=5)
    assert np.array_equal(o, ep.observations[0])
    for a in ep.actions:
        o, *_ = env.step(a)
    assert np.array_equal(o, ep.observations[-1])
    assert replay_landing(ds, 1)["return"] == _meta(ds, [1])[0]["return"]
