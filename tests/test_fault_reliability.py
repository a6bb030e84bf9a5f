"""Issue 21, items 1-6: the monitor and the faults (each test fails on the code before the fix)."""

from __future__ import annotations

import json
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

import brake_env  # noqa: F401 (registers the envs)
from baselines.fastpath import simulate_landing
from baselines.lifetime import new_life
from baselines.pid import PIDPolicy
from brake_env.faults import parse_faults
from brake_env.params import SIM_V1
from brake_env.wear import MAX_LANDINGS, BrakeState
from monitor import HUMSPipeline, SensorTrace
from monitor.wrappers import HUMSWrapper

V1 = "brake_env/AircraftBrake-v1"
SC = "heavy/wet_asphalt"
SHORT = replace(SIM_V1, max_time=8.0)


def _land(env, **reset):
    """One PID landing from a reset with ``reset``'s arguments; the last step's info."""
    pid = PIDPolicy()
    obs, _ = env.reset(**reset)
    done = False
    while not done:
        obs, _, te, tr, info = env.step(pid(obs))
        done = te or tr
    return info


def _result(faults, seed=0, scenario=None):
    camp, rng = new_life("nominal", seed, faults=faults)
    return simulate_landing(camp, rng, scenario, record=True)


# ---- item 1: a simulated sensor fault is a sensor-fault flag, never an exception -------------------
HUGE_SENSOR_FAULTS = (
    "speed_gain:gain=3",
    "pressure_noise:factor=1000",
    "pressure_spikes:amplitude=3e7",
    "wheel_gain:gain=5",
    "speed_bias:bias=100",
    "speed_gain:gain=0.01",
    "pressure_gain:gain=1e-4",
    "wheel_bias:bias=-500",
    "pressure_bias:bias=-5e6",
    "speed_drift:rate=500",
)


@pytest.mark.parametrize("spec", HUGE_SENSOR_FAULTS)
def test_hums_wrapper_flags_a_huge_simulated_sensor_fault_and_stays_usable(spec):
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT, faults=spec))
    h = _land(env, seed=0)["hums"]
    assert h["sensor_fault"] or (not h["valid"] and h["invalid_reason"]), h
    assert not h["flag"]
    if h["sensor_fault"]:
        assert h["suspected"] and h["sensor_reasons"]
        assert not any("must be in" in r for r in h["sensor_reasons"])  # (no blame on the user's units)
    h = _land(env)["hums"]  # the env and the monitor go on, with the fault
    assert h["landing"] == 2
    h = _land(env, options={"faults": None})["hums"]
    assert h["landing"] == 3 and h["valid"] and not h["sensor_fault"]


@pytest.mark.parametrize("spec", HUGE_SENSOR_FAULTS[:5])
def test_the_fast_path_monitor_flags_a_huge_sensor_fault(spec):
    """brake-lifetime --fault and the lockstep lives: the pipeline on the fast path's LandingResult."""
    res = _result(spec)
    rep = HUMSPipeline().process(res, res.summary["scenario"])
    assert rep.sensor_fault and rep.suspected and rep.valid
    assert rep.landing == 1


def test_lifetime_runners_go_through_a_huge_sensor_fault():
    from train.lives import run_lifetime_with_hums, run_lives_with_hums

    spec = "speed_gain:gain=3,onset_landing=2,end_landing=3"
    r = run_lifetime_with_hums("nominal", 0, faults=spec, max_landings=4)
    assert len(r["flag"]) == 4 and not any(r["flag"])
    ((j, r2),) = list(run_lives_with_hums([("nominal", 0, spec, 4)], lanes=1))
    assert r2["rul_est"] == r["rul_est"]


def test_a_user_trace_in_the_wrong_units_still_blames_the_units():
    res = _result(None)
    tr = SensorTrace.from_array(res.trace)
    kmh = SensorTrace(tr.t, tr.v_meas * 3.6, tr.omega_meas, tr.p_meas, current=tr.current)
    with pytest.raises(ValueError, match="must be in m/s"):
        HUMSPipeline().process(kmh, res.summary["config"])


def test_hums_wrapper_is_not_stuck_when_processing_fails(monkeypatch):
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT))
    real = env.pipeline.process
    calls = []

    def failing(*a, **k):
        calls.append(1)
        if len(calls) == 1:
            raise RuntimeError("boom")
        return real(*a, **k)

    monkeypatch.setattr(env.pipeline, "process", failing)
    with pytest.raises(RuntimeError, match="boom"):
        _land(env, seed=0)
    _, info = env.reset()
    assert "hums_interrupted" not in info  # (the failed landing is not processed again as a cut one)
    h = _land(env)["hums"]  # a landing processed alone: no leftover samples of the failed one
    assert h["valid"] and h["landing"] == 3 and env.unwrapped.brake_state.landings == 3  # (synced with the brake)


def test_hums_wrapper_keeps_the_landing_when_the_env_refuses_a_reset():
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT))
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([-0.5], np.float32))
    with pytest.raises(ValueError, match="extra_delay"):
        env.reset(options={"faults": "extra_delay:delay=0.5"})
    _, info = env.reset()
    cut = info["hums_interrupted"]
    assert cut["landing"] == 1 and env.unwrapped.brake_state.landings == 1
    assert env.pipeline.landings == 1


# ---- item 2: the commanded current survives; a trace without it says so ------------------------------
def test_array_and_csv_traces_keep_the_commanded_current(tmp_path):
    res = _result(None)
    tr = SensorTrace.from_array(res.trace)
    assert tr.current is not None and np.array_equal(tr.current, res.column("current"))
    path = tmp_path / "landing.csv"
    tr.to_csv(path)
    back = SensorTrace.from_csv(path)
    assert back.current is not None and np.array_equal(back.current, tr.current)
    assert np.array_equal(back.p_meas, tr.p_meas)


@pytest.mark.parametrize("bias", [1e5, 5e5])
def test_a_pressure_offset_is_caught_on_array_and_csv_traces(tmp_path, bias):
    res = _result(f"pressure_bias:bias={bias}")
    path = tmp_path / "landing.csv"
    SensorTrace.from_array(res.trace).to_csv(path)
    for trace in (res.trace, SensorTrace.from_array(res.trace), SensorTrace.from_csv(path)):
        rep = HUMSPipeline().process(trace, res.summary["config"])
        assert rep.pressure_checked and rep.sensor_fault and rep.suspected[0] == "pressure"


def test_a_trace_without_current_says_so_warns_once_or_is_refused():
    from monitor.pipeline import MissingCurrentWarning

    results = [_result(None, seed=s) for s in (0, 1)]
    pipe = HUMSPipeline()
    with pytest.warns(MissingCurrentWarning, match="pressure_checked=False"):
        r1 = pipe.process(results[0].trace[:, :4], results[0].summary["config"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r2 = pipe.process(results[1].trace[:, :4], results[1].summary["config"])
    assert not r1.pressure_checked and not r2.pressure_checked and r1.valid and r2.valid
    assert r1.to_dict()["pressure_checked"] is False
    assert HUMSPipeline().process(results[0], results[0].summary["config"]).pressure_checked
    strict = HUMSPipeline(strict=True)
    with pytest.raises(ValueError, match="commanded-current"):
        strict.process(results[0].trace[:, :4], results[0].summary["config"])
    assert strict.landings == 0
    rep = HUMSPipeline(strict=True, on_invalid="skip").process(results[0].trace[:, :4], "heavy")
    assert not rep.valid and "current" in rep.invalid_reason
    assert HUMSPipeline(strict=True).process(results[0], results[0].summary["config"]).valid


# ---- item 3: a wrong time base is refused ------------------------------------------------------------
@pytest.mark.parametrize("dt", [0.015, 0.005, 0.0105, 0.02])
def test_a_trace_in_another_time_base_is_refused_with_its_period(dt):
    res = _result(None)
    tr = SensorTrace.from_array(res.trace)
    n = tr.t.shape[0]
    stretched = SensorTrace(np.arange(n) * dt, tr.v_meas, tr.omega_meas, tr.p_meas, current=tr.current)
    with pytest.raises(ValueError, match=f"sample period is {dt:g} s"):
        HUMSPipeline().process(stretched, res.summary["config"])
    rep = HUMSPipeline(on_invalid="skip").process(stretched, res.summary["config"])
    assert not rep.valid and not rep.flag and f"{dt:g} s" in rep.invalid_reason
    assert HUMSPipeline(sample_period=dt).process(stretched, res.summary["config"]).landing == 1


def test_the_configured_period_passes_within_jitter():
    res = _result(None)
    tr = SensorTrace.from_array(res.trace)
    n = tr.t.shape[0]
    for dt in (0.01, 0.01 * 1.005, 0.01 * 0.996):
        ok = SensorTrace(np.arange(n) * dt, tr.v_meas, tr.omega_meas, tr.p_meas, current=tr.current)
        assert HUMSPipeline().process(ok, res.summary["config"]).valid
    with pytest.raises(ValueError, match="sample_period"):
        HUMSPipeline(sample_period=0.0)


# ---- item 4: every fault and state checked before anything changes ------------------------------------
@pytest.mark.parametrize(
    "spec",
    ["extra_delay:delay=0.5", "extra_delay:delay=0.2,onset_landing=7", "extra_delay:delay=0.07+extra_delay:delay=0.07"],
)
def test_a_delay_the_kernels_cannot_hold_is_refused_at_make(spec):
    with pytest.raises(ValueError, match="extra_delay: delay .* at most 128"):
        gym.make(V1, faults=spec)
    with pytest.raises(ValueError, match="extra_delay"):
        gym.make_vec(V1, num_envs=2, vectorization_mode="vector_entry_point", faults=spec)
    with pytest.raises(ValueError, match="extra_delay"):
        new_life("nominal", 0, faults=spec)


def test_extra_delay_that_does_not_overlap_is_accepted():
    env = gym.make(V1, faults="extra_delay:delay=0.07,end_landing=1+extra_delay:delay=0.07,onset_landing=2")
    env.reset(seed=0)


def test_a_refused_reset_option_changes_nothing_mid_landing():
    env = gym.make(V1, scenario=SC)
    env.reset(seed=0)
    for _ in range(20):
        env.step(np.array([-0.5], np.float32))
    before = env.unwrapped.brake_state
    state = env.unwrapped.campaign.state.copy()
    for opts in (
        {"faults": "extra_delay:delay=0.5"},
        {"faults": "extra_delay:delay=0.5,onset_landing=40"},
        {"profile": "faulty", "faults": "accelerated_wear"},
        {"brake_state": BrakeState(landings=MAX_LANDINGS)},
    ):
        with pytest.raises(ValueError):
            env.reset(options=opts)
        assert env.unwrapped.brake_state == before and env.unwrapped.campaign.in_landing
        assert np.array_equal(env.unwrapped.campaign.state, state)
    env.step(np.array([0.2], np.float32))  # the landing goes on


def test_a_profile_change_that_conflicts_with_the_installed_faults_is_refused_before_booking():
    env = gym.make(V1, scenario=SC, faults="accelerated_wear")
    env.reset(seed=0)
    env.step(np.array([0.2], np.float32))
    before = env.unwrapped.brake_state
    with pytest.raises(ValueError, match="already has a fault"):
        env.reset(options={"profile": "faulty"})
    assert env.unwrapped.brake_state == before


def test_a_brake_state_file_with_conflicting_or_bad_faults_does_not_load(tmp_path):
    for prof, faults in (
        ("faulty", "accelerated_wear"),
        ("nominal", "no_such_fault"),
        ("nominal", "speed_bias:bias=x"),
    ):
        d = BrakeState.new(prof).to_dict()
        d["faults"] = faults
        path = tmp_path / "brake.json"
        path.write_text(json.dumps(d))
        with pytest.raises(ValueError, match="faults"):
            BrakeState.load(path)
        env = gym.make(V1, scenario=SC)
        env.reset(seed=0)
        with pytest.raises(ValueError, match="faults"):
            env.reset(options={"brake_state": d})
        assert env.unwrapped.brake_state.landings == 0 and env.unwrapped.campaign.in_landing


def test_lockstep_lives_check_every_life_before_the_first_flies():
    from baselines.lockstep import Life, iter_lives

    with pytest.raises(ValueError, match="extra_delay"):
        next(iter_lives([Life("nominal", 0), Life("nominal", 1, faults="extra_delay:delay=0.5")], lanes=1))


# ---- item 5: a malformed fault spec is a one-line error naming the fault and the field -------------
@pytest.mark.parametrize(
    "spec, words",
    [
        ([{"name": "runway_patches", "patches": 5}], ("runway_patches", "patches")),
        ([{"name": "runway_patches", "patches": "abc"}], ("runway_patches", "patches")),
        ([{"name": "runway_patches", "patches": [["x", "ice"]]}], ("runway_patches", "patches")),
        ([{"name": "runway_patches", "patches": [[10, 20, "ice"]]}], ("runway_patches", "patches")),
        ([{"name": "runway_patches", "patches": [100]}], ("runway_patches", "patches")),
        ("runway_patches:patches=abc", ("runway_patches", "patches")),
        ("runway_patches:patches=10/ice/snow", ("runway_patches", "patches")),
        ("pressure_bias:bias=5e5,bias=6e5", ("pressure_bias", "bias", "twice")),
        ("wheel_gain:gain=2,onset_landing=3,gain=2.5", ("wheel_gain", "gain", "twice")),
        ("speed_gain:gain=2,onset_landing=3,onset_landing=4", ("speed_gain", "onset_landing", "twice")),
        ('[{"name": "pressure_bias", "bias": 5e5, "bias": 6e5}]', ("pressure_bias", "bias", "twice")),
        ("speed_drift:rate=1e300", ("speed_drift", "rate")),
        ("pressure_bias:bias=1e30", ("pressure_bias", "bias")),
        ("wheel_spikes:amplitude=1e200", ("wheel_spikes", "amplitude")),
        ("mu_step:onset_landing=100000000000", ("mu_step", "onset_landing")),
        ([{"name": "pressure_bias", "bias": "abc"}], ("pressure_bias", "bias")),
        ([{"name": "slow_valve", "factor": [0.5]}], ("slow_valve", "factor")),
    ],
)
def test_a_malformed_fault_spec_is_a_one_line_error_naming_fault_and_field(spec, words):
    with pytest.raises(ValueError) as exc:
        parse_faults(spec)
    msg = str(exc.value)
    assert "\n" not in msg and all(w in msg for w in words), msg


def test_a_profile_file_that_includes_itself_is_refused(tmp_path, monkeypatch):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps([{"name": "pressure_bias"}, f"@{a}"]))
    with pytest.raises(ValueError, match="includes itself"):
        parse_faults(f"@{a}")
    a.write_text(json.dumps([f"@{b}"]))
    b.write_text(json.dumps(["speed_bias", f"@{a}"]))
    with pytest.raises(ValueError, match="includes itself"):
        parse_faults(f"@{b}")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "c.json").write_text(json.dumps(["@./c.json"]))
    with pytest.raises(ValueError, match="includes itself"):
        gym.make(V1, faults="@c.json")
    (tmp_path / "d.json").write_text(json.dumps(["speed_bias:bias=1", "@e.json"]))
    (tmp_path / "e.json").write_text(json.dumps([{"name": "wheel_bias", "bias": 2.0}]))
    assert parse_faults("@d.json").names() == ["speed_bias", "wheel_bias"]  # (nesting without a cycle works)


def test_brake_faults_takes_a_fault_profile_file(tmp_path, capsys):
    from brake_env.cli import fault_arg
    from brake_env.faults import fault_text
    from train.cli.faults import main

    good = tmp_path / "bias.json"
    good.write_text(json.dumps([{"name": "pressure_bias", "bias": -5e5}]))
    assert fault_text(f"@{good}") == "pressure_bias:bias=-500000.0"
    assert fault_arg(f"@{good}") == "pressure_bias:bias=-500000.0"
    from train.fault_study import fault_spec

    onsets = tmp_path / "onsets.json"  # (a profile file's usual onsets: brake-faults' standard ones)
    onsets.write_text(json.dumps([{"name": "pressure_bias", "bias": 2e5, "onset_landing": 41, "end_landing": 50}]))
    assert parse_faults(fault_spec(fault_arg(f"@{onsets}"))).faults == parse_faults(f"@{onsets}").faults
    patches = tmp_path / "patches.json"
    patches.write_text(json.dumps({"name": "runway_patches", "patches": [[30, "snow"], [90, "ice"]]}))
    assert parse_faults(fault_text(f"@{patches}")).faults == parse_faults(f"@{patches}").faults
    for bad, words in (
        ('[{"name": "runway_patches", "patches": 5}]', "patches"),
        ('["pressure_bias", "speed_bias"]', "one fault"),
        ('[{"name": "pressure_bias", "bias": 1, "bias": 2}]', "twice"),
    ):
        path = tmp_path / "bad.json"
        path.write_text(bad)
        with pytest.raises(SystemExit) as exc:
            main(["--fault", f"@{path}", "--seeds", "1", "--out", str(tmp_path / "out")])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "Traceback" not in err[0], err


# ---- item 6: a brake at the documented maximum of landings --------------------------------------------
def test_a_brake_at_the_maximum_of_landings_is_refused_before_it_flies():
    env = gym.make(V1, scenario=SC, sim=SHORT)
    full = BrakeState(landings=MAX_LANDINGS)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="10,000,000 landings"):
        env.reset(seed=0, options={"brake_state": full})
    assert env.unwrapped.brake_state.landings == 0 and env.unwrapped.campaign.in_landing
    last = BrakeState(landings=MAX_LANDINGS - 1)
    env.reset(options={"brake_state": last})
    done = False
    while not done:
        _, _, te, tr, info = env.step(np.array([0.2], np.float32))
        done = te or tr
    assert info["brake_state"]["landings"] == MAX_LANDINGS
    with pytest.raises(ValueError, match="install a new brake"):
        env.reset()
    assert env.unwrapped.brake_state.landings == MAX_LANDINGS
    _, info = env.reset(seed=1)
    assert info["landing_number"] == 1
    camp, rng = new_life("nominal", 0)
    camp.brake = full
    with pytest.raises(ValueError, match="10,000,000"):
        camp.begin_landing(rng)


def test_the_hums_wrapper_follows_a_brake_near_the_maximum():
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT))
    env.reset(seed=0, options={"brake_state": BrakeState(landings=MAX_LANDINGS - 1)})
    pid, done = PIDPolicy(), False
    obs = env.unwrapped.campaign.obs
    while not done:
        obs, _, te, tr, info = env.step(pid(obs))
        done = te or tr
    assert info["hums"]["landing"] == MAX_LANDINGS
    with pytest.raises(ValueError, match="install a new brake"):
        env.reset()
    env.reset(seed=2)
    assert env.pipeline.landings == 0


# ---- the fuzzer ----------------------------------------------------------------------------------------
def test_fault_spec_fuzzing_holds_its_invariant():
    from train.fuzzing import fuzz_faults

    c = fuzz_faults(40, seed=7)
    assert c["specs"] == 40 and c["rejected"] > 0 and c["landings"] > 0


def test_fuzz_cli_runs_the_fault_spec_fuzzing(capsys):
    from train.cli.fuzz import main

    assert main(["--steps", "64", "--fault-specs", "5", "--max-time", "5"]) == 0
    assert "5 fault specs" in capsys.readouterr().out


def test_brake_lifetime_cli_goes_through_a_huge_sensor_fault(tmp_path, capsys):
    from life_cli import life_main as main

    out = tmp_path / "life.json"
    main(["--fault", "speed_gain:gain=3,onset_landing=2,end_landing=3", "--no-progress", "--json", str(out)])
    doc = json.loads(out.read_text())
    assert doc["fault_names"] == ["speed_gain"] and doc["worn_out"]


def test_a_campaign_given_faults_by_hand_is_unchanged_when_its_landing_cannot_begin():
    camp, rng = new_life("nominal", 0)
    camp.brake = replace(camp.brake, tire_wear=1.0)  # (the tire would be replaced at touchdown)
    camp.faults = parse_faults("extra_delay:delay=0.5")
    before = camp.brake
    with pytest.raises(ValueError, match="extra_delay"):
        camp.begin_landing(rng)
    assert camp.brake == before and not camp.in_landing


def test_strict_trace_readers_refuse_a_trace_without_current(tmp_path):
    res = _result(None)
    path = tmp_path / "no_current.csv"
    SensorTrace.from_array(res.trace[:, :4]).to_csv(path)
    assert SensorTrace.from_csv(path).current is None
    with pytest.raises(ValueError, match="current"):
        SensorTrace.from_csv(path, strict=True)
    with pytest.raises(ValueError, match="current"):
        SensorTrace.from_array(res.trace[:, :4], strict=True)
    assert SensorTrace.from_array(res.trace, strict=True).current is not None


def test_runway_patch_errors_name_the_field():
    for spec in (
        "runway_patches:patches=10/lava",
        "runway_patches:patches=300/ice;100/snow",
        "speed_spikes+speed_spikes",
    ):
        with pytest.raises(ValueError) as exc:
            parse_faults(spec)
        assert ("patches" in str(exc.value)) or ("speed_spikes" in str(exc.value))


@pytest.mark.parametrize(
    "state",
    [
        {"landings": MAX_LANDINGS},
        {"landings": 5, "tire_landings": MAX_LANDINGS},
        {"landings": 5, "tire_wear": 1.0, "tire_replacements": MAX_LANDINGS},
    ],
)
def test_every_counter_at_its_maximum_is_refused_before_the_landing(state):
    env = gym.make(V1, scenario=SC, sim=SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="10,000,000"):
        env.reset(options={"brake_state": BrakeState(**state)})
    assert env.unwrapped.brake_state.landings == 0 and env.unwrapped.campaign.in_landing
    below = {k: v - 1 if isinstance(v, int) and v == MAX_LANDINGS else v for k, v in state.items()}
    env.reset(options={"brake_state": BrakeState(**below)})  # one below: that landing flies and ends
    done = False
    while not done:
        _, _, te, tr, info = env.step(np.array([0.2], np.float32))
        done = te or tr
    env.reset(seed=1)


def test_an_env_whose_first_reset_is_refused_stays_usable():
    for opts in ({"faults": "extra_delay:delay=0.5"}, {"brake_state": BrakeState(landings=MAX_LANDINGS)}):
        env = gym.make(V1, scenario=SC)
        with pytest.raises(ValueError):
            env.reset(seed=0, options=opts)
        env.reset(seed=0)
        for _ in range(3):
            env.step(np.array([0.1], np.float32))


def test_a_simulated_landing_with_non_finite_samples_gives_an_invalid_report(monkeypatch):
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT))
    env.reset(seed=0)
    camp = env.unwrapped.campaign
    real_step = camp.step

    def step(a):  # a sensor that reads inf (no fault of the library does, within its ranges)
        out = real_step(a)
        camp.last_measurement = (float("inf"), *camp.last_measurement[1:])
        return out

    monkeypatch.setattr(camp, "step", step)
    done = False
    while not done:
        _, _, te, tr, info = env.step(np.array([0.2], np.float32))
        done = te or tr
    assert not info["hums"]["valid"] and "NaN or infinite" in info["hums"]["invalid_reason"]
    assert info["hums"]["landing"] == 1
    monkeypatch.undo()
    assert _land(env)["hums"]["landing"] == 2


@pytest.mark.parametrize(
    "spec", ["accelerated_wear:mu_drop_per_landing=1,mu_drop_max=1,onset_landing=1", "accelerated_wear:mu_drop_max=0.5"]
)
def test_a_friction_drop_beyond_the_level_never_breaks_a_landing(spec):
    """(A sibling of item 6: a negative friction level gave a negative brake energy, which the brake
    state refused at the landing's end, and at every later reset.)"""
    env = HUMSWrapper(gym.make(V1, scenario=SC, sim=SHORT, faults=spec))
    info = _land(env, seed=0, options={"wear_fraction": 0.9})  # (past the default onset, landing 51)
    for _ in range(3):
        info = _land(env)
        assert info["landing"]["mu_b_level"] >= 0.0 and info["brake_state"]["energy"] >= 0.0


def test_one_fault_as_a_json_object_string_is_parsed_like_a_list_of_one():
    """A JSON object given as text is one fault, as a dict is (it was read as NAME:key=value)."""
    obj = '{"name": "pressure_bias", "bias": 1e5}'
    assert parse_faults(obj).faults == parse_faults(f"[{obj}]").faults == parse_faults(json.loads(obj)).faults
    with pytest.raises(ValueError, match="pressure_bias: bias must be a finite number"):
        parse_faults('{"name": "pressure_bias", "bias": true}')
    with pytest.raises(ValueError, match="not valid JSON"):
        parse_faults('{"name": "pressure_bias", "bias": 1e5')
