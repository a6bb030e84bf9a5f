"""Reliability regressions (issue 7): atomic saves, wear of interrupted landings, copies of the
vector env, validated configuration and brake states. Each test fails on the code before the fix."""

from __future__ import annotations

import copy
import json
import multiprocessing as mp
import os
import pickle

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brake_env
from brake_env import files
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SimulationParams
from brake_env.vector import AircraftBrakeVectorEnv
from brake_env.wear import BrakeState
from monitor.gmm import NominalWearModel

# ---- 1. atomic saves ----------------------------------------------------------------------------


def _good_state() -> BrakeState:
    return BrakeState(gamma=1.5e9, landings=12, energy=3.0e7)


def test_failed_save_midway_leaves_the_old_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "brake.json"
    _good_state().save(path)
    before = path.read_bytes()

    class DiskFull(OSError):
        pass

    real_open = open

    def failing_open(fd, mode="r", *a, **kw):  # the temporary file accepts a few bytes, then the disk is full
        f = real_open(fd, mode, *a, **kw)
        write = f.write

        def partial(data):
            write(data[:5])
            raise DiskFull(28, "No space left on device")

        f.write = partial
        return f

    monkeypatch.setattr(files, "open", failing_open, raising=False)
    with pytest.raises(OSError, match="previous file left intact"):
        BrakeState(gamma=9.9e9, landings=99).save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert BrakeState.load(path) == _good_state()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["brake.json"]  # no temporary file left behind


def test_failed_model_save_leaves_the_old_model(tmp_path, monkeypatch):
    path = tmp_path / "gmm.json"
    m = NominalWearModel.load()
    m.save(path)
    before = path.read_bytes()
    monkeypatch.setattr(files.os, "fsync", lambda fd: (_ for _ in ()).throw(OSError(5, "I/O error")))
    with pytest.raises(OSError):
        m.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before


def _hammer(path: str, k: int, rounds: int) -> None:
    for r in range(rounds):
        BrakeState(gamma=float(k * 1000 + r), landings=r).save(path)


def test_concurrent_writers_and_readers_never_see_a_corrupt_file(tmp_path):
    path = tmp_path / "brake.json"
    _good_state().save(path)
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_hammer, args=(str(path), k, 150)) for k in range(2)]
    for p in procs:
        p.start()
    reads = 0
    while any(p.is_alive() for p in procs):
        BrakeState.load(path)  # raises on a torn or mixed file
        reads += 1
    for p in procs:
        p.join()
        assert p.exitcode == 0
    s = BrakeState.load(path)
    assert s.landings == 149 and reads > 0
    assert [p.name for p in tmp_path.iterdir()] == ["brake.json"]


def test_atomic_open_refuses_a_folder_and_keeps_permissions(tmp_path):
    with pytest.raises(IsADirectoryError):
        files.atomic_write_text(tmp_path, "x")
    f = tmp_path / "out.txt"
    f.write_text("old")
    os.chmod(f, 0o640)
    files.atomic_write_text(f, "new")
    assert f.read_text() == "new" and (os.stat(f).st_mode & 0o777) == 0o640


def test_json_lines_log_drops_a_torn_last_line(tmp_path):
    log = files.JsonLinesLog(tmp_path / "runs.jsonl")
    log.start({"k": 3})
    log.append({"seed": 0})
    log.append({"seed": 1})
    with open(log.path, "ab") as f:
        f.write(b'{"seed": 2, "li')  # killed inside a write
    header, recs = log.read()
    assert header == {"k": 3} and recs == [{"seed": 0}, {"seed": 1}]
    log.append({"seed": 2})
    assert log.read()[1][-1] == {"seed": 2}


# ---- 2. wear of interrupted landings ------------------------------------------------------------


def test_time_limit_wrapper_keeps_the_wear_of_cut_landings():
    from baselines import PIDPolicy

    env = gym.wrappers.TimeLimit(AircraftBrakeEnv(true_state_info=True), max_episode_steps=300)
    pid = PIDPolicy()
    obs, _ = env.reset(seed=0)
    last_gamma = 0.0
    for _landing in range(5):
        pid.reset()
        for _ in range(300):
            obs, _, te, tr, info = env.step(pid(obs))
            assert info["true_state"]["gamma"] >= last_gamma
            last_gamma = info["true_state"]["gamma"]
            if te or tr:
                break
        assert tr and not te
        obs, info = env.reset()
        cut = info["interrupted_landing"]
        assert cut["end_reason"] == "interrupted" and cut["interrupted"] and cut["wear_gamma"] > 0
        assert info["true_state"]["gamma"] == last_gamma  # no fall back to the value before the landing
    b = env.unwrapped.brake_state
    assert b.landings == 5 and b.interrupted == 5 and b.gamma == pytest.approx(last_gamma, rel=0, abs=0)
    assert b.rul < 1.0


def test_reset_mid_landing_counts_the_landing_and_landing_end_does_not_double_count():
    env = AircraftBrakeEnv(scenario="heavy/dry_asphalt")
    env.reset(seed=1)
    for _ in range(50):
        env.step(np.zeros(1, np.float32))
    _, info = env.reset()
    assert info["landing_number"] == 2 and "interrupted_landing" in info
    g1 = env.brake_state.gamma
    assert g1 > 0
    while True:  # this landing ends on its own
        _, _, te, tr, info = env.step(np.zeros(1, np.float32))
        if te or tr:
            break
    assert info["brake_state"]["landings"] == 2 and info["brake_state"]["interrupted"] == 1
    _, info = env.reset()
    assert "interrupted_landing" not in info
    assert env.brake_state.landings == 2 and env.brake_state.gamma > g1


def test_vector_reset_mask_keeps_the_wear_of_a_running_sub_env():
    venv = AircraftBrakeVectorEnv(2, scenario="heavy/dry_asphalt")
    venv.reset(seed=0)
    for _ in range(40):
        venv.step(np.zeros((2, 1), np.float32))
    _, info = venv.reset(options={"reset_mask": np.array([True, False])})
    b0, b1 = venv.brake_states
    assert b0.landings == 1 and b0.interrupted == 1 and b0.gamma > 0
    assert b1.landings == 0 and b1.gamma == 0
    assert info["_interrupted_landing"].tolist() == [True, False]
    # the same as a single env reset mid-landing after the same actions
    env = AircraftBrakeEnv(scenario="heavy/dry_asphalt")
    env.reset(seed=0)
    for _ in range(40):
        env.step(np.zeros(1, np.float32))
    env.reset()
    assert env.brake_state == b0


def test_version_1_brake_state_files_are_migrated(tmp_path):
    p = tmp_path / "old.json"
    d = _good_state().to_dict()
    d["version"] = 1
    del d["interrupted"]
    p.write_text(json.dumps(d))
    s = BrakeState.load(p)
    assert s == _good_state() and s.interrupted == 0
    assert s.to_dict()["version"] == 4  # migrated on to the current version (tire added in 3, faults in 4)


SEQ = st.lists(
    st.one_of(
        st.tuples(st.just("step"), st.integers(1, 400), st.floats(-1, 1)),
        st.tuples(st.just("reset"), st.none(), st.none()),
        st.tuples(st.just("truncate"), st.integers(1, 60), st.none()),
    ),
    min_size=1,
    max_size=12,
)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seq=SEQ, seed=st.integers(0, 2**31 - 1))
def test_wear_is_monotone_over_any_call_sequence_single_env(seq, seed):
    sim = SimulationParams(max_time=2.5)
    env = AircraftBrakeEnv(sim=sim, true_state_info=True)
    env.reset(seed=seed)
    last, landings = 0.0, 0
    for op, n, a in seq:
        if op == "reset":
            env.reset()
        else:
            for _ in range(n):
                _, _, te, tr, info = env.step(np.array([0.5 if a is None else a], np.float32))
                g = info["true_state"]["gamma"]
                assert g >= last
                last = g
                if te or tr:
                    env.reset()
                    break
            else:
                if op == "truncate":
                    env.reset()  # what a wrapper's truncation leads to
        b = env.brake_state
        assert b.gamma >= 0 and b.landings >= landings and b.interrupted <= b.landings
        landings = b.landings
        assert env.campaign.true_state()["gamma"] >= last
        last = env.campaign.true_state()["gamma"]


VSEQ = st.lists(
    st.one_of(
        st.tuples(st.just("step"), st.integers(1, 300)),
        st.tuples(st.just("reset_mask"), st.lists(st.booleans(), min_size=3, max_size=3)),
        st.tuples(st.just("reset"), st.none()),
    ),
    min_size=1,
    max_size=8,
)


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seq=VSEQ, seed=st.integers(0, 2**31 - 1))
def test_wear_is_monotone_over_any_call_sequence_vector_env(seq, seed):
    venv = AircraftBrakeVectorEnv(3, sim=SimulationParams(max_time=2.0), true_state_info=True)
    venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    last = np.zeros(3)
    landings = np.zeros(3)
    for op, arg in seq:
        if op == "step":
            for _ in range(arg):
                _, _, _, _, info = venv.step(rng.uniform(-1, 1, (3, 1)).astype(np.float32))
                g = info["true_state"]["gamma"]
                assert (g >= last).all()
                last = g
        elif op == "reset_mask":
            _, info = venv.reset(options={"reset_mask": np.array(arg)})
            g = info["true_state"]["gamma"]
            assert (g >= last).all()
            last = g
        else:
            _, info = venv.reset()
            last = np.maximum(last, info["true_state"]["gamma"])
            assert (info["true_state"]["gamma"] >= last).all()
        now = np.array([b.landings for b in venv.brake_states])
        assert (now >= landings).all()
        landings = now


# ---- 4. copies of the vector env ----------------------------------------------------------------


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
@pytest.mark.parametrize("at", [10, 300])  # before and after a noise-block refill (256 steps)
def test_copied_vector_env_continues_bit_identically(how, at):
    venv = gym.make_vec(brake_env.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    venv.reset(seed=5)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.6, 0.4, (at + 700, 3, 1)).astype(np.float32)
    for a in acts[:at]:
        venv.step(a)
    twin = pickle.loads(pickle.dumps(venv)) if how == "pickle" else copy.deepcopy(venv)
    for a in acts[at:]:
        o1, r1, te1, tr1, i1 = venv.step(a)
        o2, r2, te2, tr2, i2 = twin.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2)
        if "landing" in i1:
            d1, d2 = i1["landing"]["stopping_distance_m"], i2["landing"]["stopping_distance_m"]
            assert np.array_equal(d1, d2)
    assert venv.unwrapped.brake_states == twin.unwrapped.brake_states
    # the copy steps its own arrays, not the original's
    for e in twin.unwrapped.envs:
        assert any(e.campaign.state.base is b for b in (twin.unwrapped.S,))


# ---- 5. the monitor refuses implausible traces ------------------------------------------------


@pytest.fixture(scope="module")
def pid_life_traces():
    """Six PID landings of one nominal brake (fast path): (trace array, config name)."""
    from baselines.fastpath import simulate_landing
    from brake_env.landing import BrakeCampaign

    camp = BrakeCampaign()
    rng = np.random.default_rng(3)
    out = []
    for _ in range(6):
        res = simulate_landing(camp, rng)
        out.append((res.trace[:, :4].copy(), res.summary["config"]))
    return out


def _bad_variants(tr):
    t, v, w, p = (tr[:, k].copy() for k in range(4))
    drop = tr.copy()
    k0 = len(t) // 3
    drop[k0 : k0 + 20, 1:] = 0.0  # 0.2 s of all-zero samples
    return {
        "pressure in bar": np.column_stack([t, v, w, p / 1e5]),
        "pressure in psi": np.column_stack([t, v, w, p / 6894.76]),
        "pressure sign flipped": np.column_stack([t, v, w, -p]),
        "time in ms": np.column_stack([t * 1000, v, w, p]),
        "omega in rpm": np.column_stack([t, v, w * 60 / (2 * np.pi), p]),
        "speed in km/h": np.column_stack([t, v * 3.6, w, p]),
        "0.2 s dropout": drop,
    }


@pytest.mark.parametrize(
    "case",
    [
        "pressure in bar",
        "pressure in psi",
        "pressure sign flipped",
        "time in ms",
        "omega in rpm",
        "speed in km/h",
        "0.2 s dropout",
    ],
)
def test_pipeline_rejects_implausible_traces_and_keeps_its_state(pid_life_traces, case):
    from monitor import HUMSPipeline

    pipe = HUMSPipeline()
    tr, cfg = pid_life_traces[0]
    bad = _bad_variants(tr)[case]
    with pytest.raises(ValueError):
        pipe.process(bad, cfg)
    assert pipe.landings == 0 and pipe.gamma == 0.0 and pipe.c_e == 0.0
    skip = HUMSPipeline(on_invalid="skip")
    rep = skip.process(bad, cfg)
    assert not rep.valid and rep.invalid_reason and not rep.flag and rep.energy == 0.0
    assert skip.gamma == 0.0 and skip.rul == 1.0 and skip.landings == 1
    rep = skip.process(tr, cfg)  # the next good landing is processed normally
    assert rep.valid and rep.gamma > 0 and rep.landing == 2


def test_pipeline_rejects_duplicates_and_out_of_order_landings(pid_life_traces):
    from monitor import HUMSPipeline
    from monitor.pipeline import SensorTrace

    pipe = HUMSPipeline()
    (t0, c0), (t1, c1) = pid_life_traces[:2]
    pipe.process(t0, c0)
    with pytest.raises(ValueError, match="duplicate"):
        pipe.process(t0, c0)
    assert pipe.landings == 1
    with pytest.raises(ValueError, match="out of order"):
        pipe.process(t1, c1, landing=1)
    a = SensorTrace.from_array(t1)
    late = SensorTrace(a.t, a.v_meas, a.omega_meas, a.p_meas, landing=5)
    with pytest.raises(ValueError, match="missing"):
        pipe.process(late, c1)
    rep = pipe.process(t1, c1, landing=2)
    assert rep.valid and rep.landing == 2
    skip = HUMSPipeline(on_invalid="skip")
    skip.process(t0, c0)
    rep = skip.process(t0, c0)
    assert not rep.valid and "duplicate" in rep.invalid_reason and skip.landings == 1


def test_every_good_pid_landing_passes_the_checks(pid_life_traces):
    from monitor import HUMSPipeline

    pipe = HUMSPipeline()
    for k, (tr, cfg) in enumerate(pid_life_traces, start=1):
        assert pipe.process(tr, cfg, landing=k).valid


def test_detector_and_pipeline_reset_reject_impossible_values():
    from monitor import AnomalyDetector, HUMSPipeline

    det = AnomalyDetector.from_model()
    for c_e, mu in [(-1e12, 0.37), (np.nan, 0.37), (1e7, -0.1), (1e7, np.inf)]:
        with pytest.raises(ValueError):
            det.update(c_e, mu)
    pipe = HUMSPipeline()
    for kw in [dict(gamma=-1.0), dict(c_e=-1e12), dict(landings=1.5), dict(landings=True), dict(gamma=np.nan)]:
        with pytest.raises(ValueError):
            pipe.reset(**kw)
    pipe.reset(landings=np.int64(3))
    assert pipe.landings == 3


def test_sensor_trace_from_csv_errors(tmp_path):
    from monitor.pipeline import SensorTrace

    empty = tmp_path / "empty.csv"
    empty.write_text("")
    for path in (empty, tmp_path / "missing.csv", tmp_path):
        with pytest.raises(ValueError):
            SensorTrace.from_csv(path)
    (tmp_path / "junk.csv").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError):
        SensorTrace.from_csv(tmp_path / "junk.csv")


def test_observer_accepts_a_configuration_name(pid_life_traces):
    from monitor import TorqueObserver

    tr, cfg = pid_life_traces[0]
    obs = TorqueObserver()
    a = obs.estimate(tr[:, 1], tr[:, 2], tr[:, 3], 0.01, cfg)
    b = obs.estimate(tr[:, 1], tr[:, 2], tr[:, 3], 0.01, brake_env.get_scenario(f"{cfg}/ice"))
    assert a.energy == b.energy


def test_interrupted_landing_reaches_the_monitor():
    from monitor.wrappers import HUMSWrapper

    env = gym.wrappers.TimeLimit(HUMSWrapper(AircraftBrakeEnv(scenario="heavy/wet_asphalt")), max_episode_steps=400)
    env.reset(seed=0)
    for _ in range(400):
        _, _, te, tr, info = env.step(np.full(1, -0.5, np.float32))
        if te or tr:
            break
    assert tr and "hums" not in info  # TimeLimit outside the monitor: it did not see the end
    _, info = env.reset()
    rep = info["hums_interrupted"]
    assert rep["landing"] == 1 and rep["gamma"] > 0
    true = env.unwrapped.brake_state
    assert true.landings == 1 and rep["rul"] == pytest.approx(true.rul, abs=2e-3)


# ---- 6. configuration values ------------------------------------------------------------------


@pytest.mark.parametrize(
    "cls, kw",
    [
        ("SimulationParams", dict(wear_weight=float("nan"))),
        ("SimulationParams", dict(wear_weight=float("inf"))),
        ("SimulationParams", dict(lock_penalty=-1.0)),
        ("SimulationParams", dict(substeps=True)),
        ("SimulationParams", dict(substeps=2.0)),
        ("SimulationParams", dict(lock_slip=1.5)),
        ("SimulationParams", dict(max_time=0.0)),
        ("WheelParams", dict(radius=-0.28)),
        ("WheelParams", dict(load_share=1.2)),
        ("ActuatorParams", dict(natural_frequency=float("nan"))),
        ("ActuatorParams", dict(dead_band_current=0.05)),
        ("ActuatorParams", dict(delay=-0.01)),
        ("BrakeParams", dict(mu_phase_breaks=(0.5, 0.4, 0.9))),
        ("BrakeParams", dict(mu_landing_scatter=float("nan"))),
        ("SensorParams", dict(pressure_noise=-1.0)),
        ("AeroParams", dict(air_density=0.0)),
        ("ThrustParams", dict(static_idle_thrust="800")),
    ],
)
def test_parameter_dataclasses_reject_bad_values_naming_the_field(cls, kw):
    from brake_env import params

    field = next(iter(kw))
    with pytest.raises(ValueError, match=field):
        getattr(params, cls)(**kw)


def test_env_and_detector_arguments_are_validated():
    from monitor import DetectorParams

    for kw in [dict(wear_weight=float("nan")), dict(wear_weight=float("inf")), dict(substeps=0)]:
        with pytest.raises(ValueError):
            AircraftBrakeEnv(**kw)
    for kw in [dict(window=True), dict(window=1.5), dict(window=0), dict(alpha=2.0), dict(power=float("nan"))]:
        with pytest.raises(ValueError):
            DetectorParams(**kw)
    assert DetectorParams(window=np.int64(3)).window == 3
    assert type(SimulationParams(substeps=np.int64(5)).substeps) is int


def test_absurd_brake_state_is_refused_before_the_campaign_changes():
    env = AircraftBrakeEnv(profile="faulty")
    env.reset(seed=0)
    before = env.brake_state
    bad = {**before.to_dict(), "landings": 10**400}
    with pytest.raises(ValueError):
        env.reset(options={"brake_state": bad})
    assert env.brake_state == before
    env.reset()  # later resets still work
    env.step(np.zeros(1, np.float32))


def test_brake_state_load_errors(tmp_path):
    for name, content in [
        ("nonutf8.json", b"\xff\xfe{"),
        ("nested.json", b"[" * 100_000 + b"]" * 100_000),
        ("truncated.json", b'{"format": "aircraft-brake-gym/brake-state", "ver'),
        ("list.json", b"[1, 2]"),
    ]:
        (tmp_path / name).write_bytes(content)
        with pytest.raises(ValueError):
            BrakeState.load(tmp_path / name)
    with pytest.raises(ValueError, match="does not exist"):
        BrakeState.load(tmp_path / "missing.json")
    with pytest.raises(ValueError, match="folder"):
        BrakeState.load(tmp_path)


def test_numpy_integer_seeds_match_in_single_and_vector_env():
    a = AircraftBrakeEnv()
    o1, _ = a.reset(seed=np.int64(7))
    o2, _ = AircraftBrakeEnv().reset(seed=7)
    assert np.array_equal(o1, o2)
    venv = AircraftBrakeVectorEnv(2)
    ov, _ = venv.reset(seed=np.int64(7))
    assert np.array_equal(ov[0], o1)
    for bad in (-1, True, 1.5):
        with pytest.raises(ValueError):
            AircraftBrakeEnv().reset(seed=bad)


# ---- the fuzz command --------------------------------------------------------------------------


def test_fuzz_short_run_holds_every_invariant():
    from train.fuzzing import fuzz

    c = fuzz(60_000, seed=3)
    assert c["steps"] >= 60_000 and c["landings"] > 0 and c["interrupted"] > 0 and c["bad_actions_rejected"] >= 1


def test_fuzz_catches_wear_lost_on_interruption(monkeypatch):
    from brake_env.landing import BrakeCampaign
    from train.fuzzing import InvariantError, fuzz

    def old_behaviour(self):  # what main did before: the cut landing's wear is dropped
        self.in_landing = False
        return None

    monkeypatch.setattr(BrakeCampaign, "interrupt_landing", old_behaviour)
    with pytest.raises(InvariantError, match="interrupt"):
        fuzz(60_000, seed=3)


def test_fuzz_cli(capsys):
    from train.cli.fuzz import main

    assert main(["--steps", "5000", "--seed", "2"]) == 0
    assert "all invariants hold" in capsys.readouterr().out


def test_a_bad_seed_in_a_vector_reset_resets_nothing():
    venv = AircraftBrakeVectorEnv(3, scenario="heavy/dry_asphalt")
    venv.reset(seed=0)
    for _ in range(20):
        venv.step(np.zeros((3, 1), np.float32))
    before = venv.S.copy(), venv.brake_states
    for bad in ([1, 2, -3], [1, 2], [1, 2, 3.5], "abc", True):
        with pytest.raises(ValueError):
            venv.reset(seed=bad)
    assert np.array_equal(before[0], venv.S) and before[1] == venv.brake_states
    venv.step(np.zeros((3, 1), np.float32))  # still running
    obs, _ = venv.reset(seed=[np.int64(4), 5, 6])
    assert np.array_equal(obs[0], AircraftBrakeEnv(scenario="heavy/dry_asphalt").reset(seed=4)[0])


def test_fuzz_short_run_on_v1_holds_every_invariant():
    from train.fuzzing import fuzz

    c = fuzz(60_000, seed=5, version=1)
    assert c["landings"] > 100 and c["bad_actions_rejected"] >= 1
