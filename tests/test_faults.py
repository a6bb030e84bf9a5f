"""The fault library: every fault injected, its physical effect asserted, determinism, and the
paths it must work in (single env, vector env, fast path, pickle, saved brake states)."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.faults import FAULT_NAMES, AcceleratedWear, FaultSet, fault_class, make_fault, parse_faults

SC = "medium_a/wet_asphalt"


def open_loop(t: float) -> float:
    """An action schedule that ignores the observation: faults of the sensors leave the physics alone."""
    return -0.5 if t < 1.0 else (-0.3 if t < 3.0 else -0.6)  # about 15 s to a stop, no lock


def fly(faults=None, seed=0, sc=SC, policy="open", version=0, opts=None):
    """One landing; per control instant: time, measurements (v, omega, P), true state (v, omega, P)."""
    from baselines import PIDPolicy

    env = AircraftBrakeEnv(scenario=sc, faults=faults, version=version)
    pid = PIDPolicy()
    obs, info = env.reset(seed=seed, options=opts)
    pid.reset()
    c = env.campaign
    rows = []

    def row():
        s = c.state
        rows.append((s[K.S_T], *c.last_measurement, s[K.S_V], s[K.S_W], s[K.S_P], s[K.S_X], c.params[K.P_MUB]))

    row()
    while True:
        a = pid(obs) if policy == "pid" else np.array([open_loop(c.state[K.S_T])], np.float32)
        obs, _, te, tr, info = env.step(a)
        row()
        if te or tr:
            break
    return np.array(rows), info["landing"]


@pytest.fixture(scope="module")
def healthy():
    return fly()


def _cols(tr):
    t, vm, wm, pm, v, w, p, x, mub = tr.T
    return t, np.stack([vm, wm, pm]), np.stack([v, w, p])


SENSOR_INDEX = {"speed": 0, "wheel": 1, "pressure": 2}


@pytest.mark.parametrize("sensor", ["speed", "wheel", "pressure"])
def test_sensor_faults_change_the_reading_not_the_physics(healthy, sensor):
    h, _ = healthy
    j = SENSOR_INDEX[sensor]
    t, mh, truth = _cols(h)
    on = 1.5
    after = t >= on
    mag = {"speed": 2.0, "wheel": 5.0, "pressure": 3e5}[sensor]
    # bias: exactly the offset from the onset time on, nothing before; the true state untouched
    f, _ = fly(f"{sensor}_bias:bias={mag},onset_time={on}")
    tf, mf, truth_f = _cols(f)
    assert np.array_equal(truth_f, truth) and np.array_equal(mf[:, ~after], mh[:, ~after])
    assert np.allclose(mf[j, after] - mh[j, after], mag, rtol=0, atol=1e-6 * max(1.0, mag))
    assert np.array_equal(np.delete(mf, j, 0), np.delete(mh, j, 0))
    # gain: the reading scaled
    f, _ = fly(f"{sensor}_gain:gain=1.1,onset_time={on}")
    assert np.allclose(_cols(f)[1][j, after], 1.1 * mh[j, after])
    # drift: an offset growing at the rate
    f, _ = fly(f"{sensor}_drift:rate={mag},onset_time={on}")
    assert np.allclose(_cols(f)[1][j, after] - mh[j, after], mag * (t[after] - on), atol=1e-6 * mag)
    # stuck: the last healthy sample repeated
    f, _ = fly(f"{sensor}_stuck:onset_time={on}")
    m = _cols(f)[1][j]
    last = np.flatnonzero(~after)[-1]
    assert np.all(m[after] == mh[j, last])
    # dropout: about the probability of samples repeat the one before
    f, _ = fly(f"{sensor}_dropout:probability=0.4")
    m = _cols(f)[1][j]
    rep = np.mean(m[1:] == m[:-1])
    assert 0.3 < rep < 0.5 and np.all(np.isin(m, mh[j]))
    # spikes: +-amplitude on about the probability of samples
    f, _ = fly(f"{sensor}_spikes:probability=0.1,amplitude={mag}")
    d = _cols(f)[1][j] - mh[j]
    hit = np.abs(d) > 0
    assert 0.05 < hit.mean() < 0.15 and np.allclose(np.abs(d[hit]), mag) and (d > 0).any() and (d < 0).any()
    # noise: the deviation from the truth factor times larger
    f, _ = fly(f"{sensor}_noise:factor=4")
    e_h, e_f = mh[j] - truth[j], _cols(f)[1][j] - truth[j]
    assert 3.5 < np.std(e_f) / np.std(e_h) < 4.5


def test_actuator_faults_act_on_the_pressure(healthy):
    h, lh = healthy
    t, _, truth = _cols(h)
    p_h = truth[2]
    f, _ = fly("pressure_loss:loss=0.4")
    assert np.max(_cols(f)[2][2]) == pytest.approx(0.6 * np.max(p_h), rel=0.02)  # a lower peak pressure
    f, _ = fly("slow_valve:factor=0.25")
    rise = lambda p: t[np.argmax(p > 0.5 * p.max())]  # noqa: E731
    assert rise(_cols(f)[2][2]) > rise(p_h) + 0.02  # a slower response
    f, _ = fly("extra_delay:delay=0.05")
    first = lambda p: t[np.argmax(p > 1e5)]  # noqa: E731
    assert first(_cols(f)[2][2]) - first(p_h) == pytest.approx(0.05, abs=0.011)  # a delayed response
    f, _ = fly("stuck_valve:onset_time=2.0")  # the command of t < 2 s held: the schedule's change at 3 s is lost
    tf, _, tru = _cols(f)
    p_f = tru[2]
    n = min(len(tf), len(t))
    late = (t[:n] > 3.5) & (t[:n] < 7.0)
    assert np.ptp(p_f[:n][late]) < 0.05 * p_f.max() and np.mean(p_f[:n][late]) > 1.2 * np.mean(p_h[:n][late])
    f, _ = fly("stuck_valve:pressure=0")  # a valve stuck shut: no brake at all
    assert np.max(_cols(f)[2][2]) == 0.0


def test_brake_friction_faults_scale_the_mu_b_level(healthy):
    _, lh = healthy
    mu0 = lh["mu_b_level"]
    assert fly("mu_step:change=-0.2")[1]["mu_b_level"] == pytest.approx(0.8 * mu0)
    # the ramp and the intermittent fault over landings of one brake
    env = AircraftBrakeEnv(scenario=SC, faults="mu_ramp:rate=-0.05,max_change=-0.12,onset_landing=2")
    env0 = AircraftBrakeEnv(scenario=SC)
    ratios = []
    for k in range(5):
        env.reset(seed=3 if k == 0 else None)
        env0.reset(seed=3 if k == 0 else None)
        ratios.append(env.campaign.params[K.P_MUB] / env0.campaign.params[K.P_MUB])
        for e in (env, env0):
            while not e.step(np.array([-0.5], np.float32))[2]:
                pass
    assert ratios == pytest.approx([1.0, 0.95, 0.9, 0.88, 0.88], rel=3e-3)  # (the wear trend differs a little)
    env = AircraftBrakeEnv(scenario=SC, faults="mu_intermittent:probability=0.5,change=-0.3")
    hits = []
    for k in range(40):
        env.reset(seed=k)
        hits.append(env.campaign.params[K.P_MUB] < 0.9 * mu0)
    assert 0.3 < np.mean(hits) < 0.7


def test_runway_patches_change_the_friction_along_the_runway(healthy):
    h, _ = healthy
    f, lf = fly("runway_patches:patches=40/ice", policy="pid")
    p, lp = fly(policy="pid")
    x = p[:, 7]
    before = x < 35
    n = min(len(f), len(p))
    assert np.array_equal(f[: before.sum()], p[: before.sum()])  # the same landing up to the patch
    assert lf["stopping_distance_m"] > 2 * lp["stopping_distance_m"]  # then ice
    with pytest.raises(ValueError, match="increasing"):
        parse_faults("runway_patches:patches=300/ice;100/snow")
    with pytest.raises(ValueError, match="unknown runway"):
        parse_faults("runway_patches:patches=30/lava")
    assert n > 0


def test_accelerated_wear_is_the_faulty_profile_bit_for_bit():
    from baselines.lifetime import iter_lifetime

    a = [s for (s, _), _ in zip(iter_lifetime("faulty", 5), range(60), strict=False)]
    b = [s for (s, _), _ in zip(iter_lifetime("nominal", 5, faults="accelerated_wear"), range(60), strict=False)]
    keys = ("stopping_distance_m", "wear_gamma", "cumulative_gamma", "mu_b_level", "brake_energy_J")
    assert [[s[k] for k in keys] for s in a] == [[s[k] for k in keys] for s in b]
    assert b[49]["faults"] == [] and b[50]["faults"] == ["accelerated_wear"]
    with pytest.raises(ValueError, match="already has a fault"):
        AircraftBrakeEnv(profile="faulty", faults="accelerated_wear")


@pytest.mark.parametrize("name", FAULT_NAMES)
def test_every_fault_is_deterministic_and_the_same_in_every_path(name):
    """Same seed, same faulty landing: twice, after a pickle round trip, in the vector env."""
    import gymnasium as gym

    from brake_env import ENV_ID

    spec = name if name != "runway_patches" else "runway_patches:patches=30/snow;90/ice"
    a, la = fly(spec, seed=11, policy="pid")
    b, lb = fly(spec, seed=11, policy="pid")
    assert np.array_equal(a, b) and la == lb
    env = AircraftBrakeEnv(scenario=SC, faults=spec)
    env.reset(seed=11)
    env.step(np.array([0.0], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    runs = []
    for e in (env, clone):
        out = []
        for _ in range(60):
            o, r, te, tr, _ = e.step(np.array([-0.45], np.float32))
            out.append((o.tobytes(), r))
            if te or tr:
                break
        runs.append(out)
    assert runs[0] == runs[1]
    # the vector env (batched kernel, two lanes interleaved) gives the single env's trajectory
    single = AircraftBrakeEnv(scenario=SC, faults=spec)
    o1, _ = single.reset(seed=4)
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=SC, faults=spec)
    ov, _ = venv.reset(seed=[4, 4, 5])
    assert np.array_equal(ov[0], o1) and np.array_equal(ov[1], o1)
    for k in range(200):
        a = np.array([[-0.45 + 0.2 * np.sin(k / 9.0)]] * 3, np.float32)
        o1, r1, te, tr, _ = single.step(a[0])
        ov, rv, *_ = venv.step(a)
        assert np.array_equal(ov[0], o1) and rv[0] == r1
        if te or tr:
            break
    assert fault_class(name) in ("sensor", "actuator", "brake", "runway")


def test_healthy_landings_are_untouched_by_a_fault_outside_its_landings(healthy):
    h, lh = healthy
    f, lf = fly("pressure_bias:bias=5e5,onset_landing=2")
    assert np.array_equal(f, h) and lf["faults"] == [] and lh["faults"] == []
    env = AircraftBrakeEnv(scenario=SC, faults="wheel_bias:onset_landing=2,end_landing=3")
    seen = []
    for k in range(4):
        _, info = env.reset(seed=0 if k == 0 else None)
        seen.append(info["faults"])
        while not env.step(np.array([-0.5], np.float32))[2]:
            pass
    assert seen == [[], ["wheel_bias"], ["wheel_bias"], []]


def test_fault_specs_parse_round_trip_and_refuse_bad_input(tmp_path):
    fs = parse_faults("pressure_bias:bias=-5e5,onset_landing=41,end_landing=50+wheel_spikes:probability=0.2")
    assert fs.names() == ["pressure_bias", "wheel_spikes"] and fs.faults[0].bias == -5e5
    assert parse_faults(fs.spec) == fs and parse_faults(json.loads(fs.spec)) == fs
    path = tmp_path / "profile.json"
    path.write_text(fs.spec)
    assert parse_faults(f"@{path}") == fs
    assert parse_faults([make_fault("speed_stuck"), "mu_step"]).names() == ["speed_stuck", "mu_step"]
    assert not parse_faults(None) and not parse_faults("")
    assert isinstance(parse_faults("accelerated_wear").faults[0], AcceleratedWear)
    bad = [
        "no_such_fault",
        "pressure_bias:gain=2",
        "pressure_bias:bias=nan",
        "pressure_bias:bias",
        "speed_dropout:probability=1.5",
        "wheel_bias:onset_landing=0",
        "wheel_bias:onset_landing=5,end_landing=3",
        "wheel_bias:onset_time=-1",
        "slow_valve:factor=0",
        "extra_delay:delay=2",
        "accelerated_wear:end_landing=90",
        "mu_ramp:rate=-0.1,max_change=0.2",
        "pressure_bias:onset_time=1+pressure_gain:onset_time=2",
        '[{"name": 3}]',
        f"@{tmp_path / 'missing.json'}",
        42,
    ]
    for b in bad:
        with pytest.raises(ValueError):
            parse_faults(b)


def test_faults_through_options_and_the_saved_brake_state(tmp_path):
    env = AircraftBrakeEnv(scenario=SC)
    _, info = env.reset(seed=0, options={"faults": "pressure_bias:bias=1e5"})
    assert info["faults"] == ["pressure_bias"] and env.brake_state.faults == parse_faults("pressure_bias").spec
    while not env.step(np.array([-0.5], np.float32))[2]:
        pass
    path = tmp_path / "brake.json"
    env.brake_state.save(path)
    other = AircraftBrakeEnv(scenario=SC)
    _, info = other.reset(options={"brake_state": str(path)})  # the saved brake brings its faults
    assert info["faults"] == ["pressure_bias"] and other.campaign.faults == env.campaign.faults
    _, info = env.reset(options={"faults": None})
    assert "faults" not in info and env.brake_state.faults == ""
    # a bad fault option leaves the env as it was
    before = env.brake_state
    with pytest.raises(ValueError):
        env.reset(options={"faults": "wheel_bias:bias=inf"})
    assert env.brake_state == before
    d = json.loads(path.read_text())
    d["faults"] = "garbage_fault"
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="unknown fault"):
        other.reset(options={"brake_state": str(path)})


def test_fault_set_refuses_conflicts():
    with pytest.raises(ValueError, match="at most one"):
        FaultSet((make_fault("accelerated_wear"), make_fault("accelerated_wear")))
    with pytest.raises(ValueError, match="same onset_time"):
        parse_faults("pressure_loss:onset_time=1+stuck_valve:onset_time=2")


@pytest.mark.slow
def test_brake_faults_table_end_to_end(tmp_path, capsys):
    from train.cli.faults import main

    out = tmp_path / "f"
    assert main(["--seeds", "1", "--faults", "pressure_bias,wheel_stuck,accelerated_wear", "--out", str(out),
                 "--no-progress", "--processes", "2"]) == 0  # fmt: skip
    doc = json.loads((out / "faults.json").read_text())
    rows = {r["fault"]: r for r in doc["faults"]}
    assert set(rows) == {"nominal", "pressure_bias", "wheel_stuck", "accelerated_wear"}
    assert rows["pressure_bias"]["detection_rate"] == 1.0 and rows["pressure_bias"]["brake_flags_in_window"] == 0
    assert rows["pressure_bias"]["suspect_accuracy"] == 1.0 and rows["pressure_bias"]["detection_delay"] == 0
    aw = rows["accelerated_wear"]
    assert aw["detection_rate"] == 1.0 and aw["detection_delay"] <= 7 and aw["rul_err_after_detection"] <= 0.1
    assert rows["nominal"]["brake_alarms_per_life"] == 0
    assert {r["window"] for r in doc["roc"]} >= {1, 3} and all("accelerated_wear_detected_within_7" in r
                                                              for r in doc["roc"])  # fmt: skip
    for name in ("faults.csv", "faults.md", "roc.csv", "faults.png", "roc.png", "lives.jsonl"):
        assert (out / name).is_file()
    assert (out / "faults.md").read_text().strip() in capsys.readouterr().out
    # a rerun resumes: nothing is flown again
    mtime = (out / "lives.jsonl").stat().st_mtime_ns
    assert main(["--seeds", "1", "--faults", "pressure_bias,wheel_stuck,accelerated_wear", "--out", str(out),
                 "--no-progress"]) == 0  # fmt: skip
    assert json.loads((out / "faults.json").read_text())["faults"] == doc["faults"]
    assert (out / "lives.jsonl").stat().st_mtime_ns == mtime
    with pytest.raises(SystemExit):
        main(["--faults", "no_such", "--out", str(out)])


def test_vector_env_takes_a_fault_per_sub_env():
    import gymnasium as gym

    from brake_env import ENV_ID

    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", scenario=SC,
                        faults=["pressure_bias:bias=2e5", None, "runway_patches:patches=20/ice"])  # fmt: skip
    _, info = venv.reset(seed=[1, 1, 1])
    assert list(info["faults"][:1]) == [["pressure_bias"]] and not info["_faults"][1] and info["_faults"][2]
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", faults=["mu_step"])
