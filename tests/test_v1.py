"""AircraftBrake-v1: the learning task (reward that skidding does not pay, tire wear, end of life at
the end of the landing, history, randomized training scenarios and splits, wear-state control)."""

from __future__ import annotations

import json
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import brake_env
from baselines import PIDPolicy, ResidualPIDWrapper, SlipReferenceWrapper
from brake_env import kernels as K
from brake_env.env import HISTORY_V1, AircraftBrakeEnv
from brake_env.params import RUNWAYS, SCENARIOS, SIM_V1
from brake_env.splits import FAMILY_NAMES, SPLITS, ScenarioDistribution, ScenarioSplit, family_of, get_split
from brake_env.tire import tire_calibration
from brake_env.vector import AircraftBrakeVectorEnv
from brake_env.wear import BrakeState, calibration


def fly(env, policy, seed=0, options=None):
    obs, info = env.reset(seed=seed, options=options)
    if hasattr(policy, "reset"):
        policy.reset()
    total = 0.0
    while True:
        obs, r, te, tr, info = env.step(policy(obs))
        total += r
        if te or tr:
            return total, te, tr, info


def slip_return(runway: str, ref: float, seed: int = 0) -> float:
    """Mean v1 return over the 4 configurations on ``runway`` with a constant slip reference."""
    out = []
    for sc in (s for s in SCENARIOS if s.runway.name == runway):
        env = SlipReferenceWrapper(AircraftBrakeEnv(scenario=sc.name, version=1), slip_range=(0.0, 1.0))
        a = np.array([2.0 * ref - 1.0], np.float32)
        out.append(fly(env, lambda o, a=a: a, seed)[0])
    return float(np.mean(out))


# ---- the reward: skidding past the friction peak never pays --------------------------------
@pytest.mark.parametrize("seed", [0, 3])
def test_skidding_does_not_pay_on_ice_and_snow_but_slip_up_to_the_peak_does_on_cobblestone(seed):
    # ice has no friction peak: references above ~0.02 stop in the same distance, so the tire's
    # slip energy must cost more than the brake wear it saves
    ice = {ref: slip_return("ice", ref, seed) for ref in (0.1, 0.3, 0.5)}
    assert ice[0.3] < ice[0.1] and ice[0.5] < ice[0.1], ice
    snow = {ref: slip_return("snow", ref, seed) for ref in (0.07, 0.2)}  # peak at 0.06
    assert snow[0.2] < snow[0.07], snow
    # dry cobblestone peaks at 0.40: a 0.3 reference stops in about half the PID's distance
    cob = {ref: slip_return("dry_cobblestone", ref, seed) for ref in (0.07, 0.3)}
    assert cob[0.3] > cob[0.07], cob


def test_skidding_on_ice_saves_brake_wear_at_the_same_distance():
    """Why v0's reward could be gamed: on ice a 0.5 reference stops as short as 0.1 and wears the
    brake less, the tire taking the difference (v0 has no tire cost)."""
    out = {}
    for ref in (0.1, 0.5):
        env = SlipReferenceWrapper(AircraftBrakeEnv(scenario="medium_a/ice"), slip_range=(0.0, 1.0))
        out[ref] = fly(env, lambda o, r=ref: np.array([2 * r - 1], np.float32))[3]["landing"]
    assert out[0.5]["stopping_distance_m"] == pytest.approx(out[0.1]["stopping_distance_m"], rel=0.01)
    assert out[0.5]["wear_gamma"] < 0.7 * out[0.1]["wear_gamma"]
    assert out[0.5]["tire_energy_J"] > 3 * out[0.1]["tire_energy_J"]
    assert out[0.5]["reward_terms"]["tire_wear"] == 0.0


@pytest.mark.parametrize("scenario", ["heavy/ice", "light/dry_asphalt", "medium_b/snow"])
def test_reward_terms_sum_to_the_return_and_are_within_a_factor_of_each_other(scenario):
    env = AircraftBrakeEnv(scenario=scenario, version=1)
    ret, *_, info = fly(env, PIDPolicy())
    terms = info["landing"]["reward_terms"]
    assert set(terms) == {"progress", "time", "brake_wear", "tire_wear", "lock", "overrun"}
    assert sum(terms.values()) == pytest.approx(ret, abs=1e-9)
    assert info["landing"]["return"] == pytest.approx(ret, abs=1e-9)
    # under the PID every landing's progress is ~1 and its wear terms are O(0.1), none below 1/40 of it
    assert 0.97 < terms["progress"] < 1.0
    for k in ("time", "brake_wear", "tire_wear"):
        assert -5.0 < terms[k] < -0.02, (k, terms[k])


def test_releasing_the_brake_does_not_pay_in_v1():
    """v0's failure mode: PPO settled on releasing the brake. In v1 a released brake costs more than the PID."""
    env = AircraftBrakeEnv(scenario="medium_a/dry_concrete", version=1)
    pid = fly(env, PIDPolicy())[0]
    released, te, tr, _ = fly(env, lambda o: np.full(1, -1.0, np.float32))
    assert released < pid - 1.0


def test_locking_costs_more_than_any_rest_of_the_landing():
    """Locking at touchdown on the longest landing (heavy on ice) must not beat braking it out."""
    env = AircraftBrakeEnv(scenario="heavy/ice", version=1)
    locked, *_, info = fly(env, lambda o: np.ones(1, np.float32))
    assert info["landing"]["locked"]
    assert locked < fly(env, PIDPolicy())[0]


# ---- end of life at the end of the landing ----------------------------------------------------
def test_a_landing_that_passes_the_wear_limit_still_ends_stopped():
    gf = calibration()["gamma_f"]
    worn = BrakeState(gamma=gf * (1 - 1e-5), landings=302)
    env = AircraftBrakeEnv(scenario="heavy/dry_asphalt", version=1)
    _, te, tr, info = fly(env, PIDPolicy(), options={"brake_state": worn})
    land = info["landing"]
    assert te and not tr and land["end_reason"] == "stopped" and land["stopped"]
    assert land["end_of_life"] and info["brake_state"]["gamma"] >= gf
    assert land["stopping_distance_m"] > 150  # it rolled to a standstill, not cut at 1e-5 of a landing
    obs, info = env.reset()
    assert info["brake_replaced"] and env.brake_state.gamma == 0.0
    # v0 keeps its rule: the landing ends the instant the brake reaches gamma_f
    v0 = AircraftBrakeEnv(scenario="heavy/dry_asphalt")
    _, te, _, info = fly(v0, PIDPolicy(), options={"brake_state": worn})
    assert info["landing"]["end_reason"] == "end_of_life" and info["landing"]["end_of_life"]


def test_v1_landings_end_only_stopped_locked_or_at_the_time_limit():
    env = AircraftBrakeEnv(version=1, sim=SIM_V1.__class__(**{**SIM_V1.__dict__, "max_time": 20.0}))
    reasons = set()
    rng = np.random.default_rng(0)
    for k in range(12):
        mode = k % 3
        pol = {0: PIDPolicy(), 1: (lambda o: np.ones(1, np.float32)), 2: (lambda o: rng.uniform(-1, 1, 1))}[mode]
        _, te, tr, info = fly(env, pol, seed=k)
        reasons.add(info["landing"]["end_reason"])
        assert te != tr
        assert tr == (info["landing"]["end_reason"] == "time_limit")
    assert reasons <= {"stopped", "locked", "time_limit"} and "locked" in reasons


# ---- tire wear --------------------------------------------------------------------------------
def test_tire_wear_persists_is_reported_and_the_tire_is_replaced():
    env = AircraftBrakeEnv(version=1)
    total = 0.0
    for k in range(3):
        _, _, _, info = fly(env, PIDPolicy(), seed=1) if k == 0 else _continue(env)
        land = info["landing"]
        assert land["tire_wear"] > 0 and land["tire_wear"] == pytest.approx(
            land["tire_energy_J"] / (250 * tire_calibration()["tire_energy_per_landing_J"])
        )
        total += land["tire_wear"]
        assert info["brake_state"]["tire_wear"] == pytest.approx(total)
    assert env.brake_state.tire_landings == 3
    # a worn tire is changed before the next landing
    obs, info = env.reset(options={"brake_state": BrakeState(tire_wear=1.0, tire_landings=250, tire_locks=2)})
    assert info["tire_replaced"] and env.brake_state.tire_wear == 0 and env.brake_state.tire_replacements == 1


def _continue(env):
    pol = PIDPolicy()
    obs, _ = env.reset()
    while True:
        obs, r, te, tr, info = env.step(pol(obs))
        if te or tr:
            return None, te, tr, info


def test_a_locked_landing_is_a_tire_lock_event():
    env = AircraftBrakeEnv(scenario="light/wet_asphalt", version=1)
    _, _, _, info = fly(env, lambda o: np.ones(1, np.float32))
    assert info["landing"]["locked"] and info["landing"]["lock_event"]
    assert env.brake_state.tire_locks == 1


def test_pid_tire_life_is_the_calibrated_250_landings():
    cal = tire_calibration()
    assert cal["produced_by"].startswith("brake-calibrate --task") and cal["tire_life_landings"] == 250
    # the PID's tire slip energy per landing is 5-7 % of the brake's (measured 6.9 %)
    assert 0.05 < cal["tire_energy_per_landing_J"] / cal["brake_energy_per_landing_J"] < 0.08
    # the mean over the 32 scenarios on a new brake is within 5 % of the calibrated life-long mean
    e = [fly(AircraftBrakeEnv(scenario=s.name, version=1), PIDPolicy())[3]["landing"]["tire_wear"] for s in SCENARIOS]
    assert 1 / np.mean(e) == pytest.approx(250, rel=0.05)


def test_brake_state_v3_round_trip_and_v2_migration(tmp_path):
    s = BrakeState(gamma=1e9, landings=10, energy=2e7, tire_wear=0.3, tire_landings=7, tire_locks=1,
                   tire_replacements=2)  # fmt: skip
    p = tmp_path / "b.json"
    s.save(p)
    assert BrakeState.load(p) == s and json.loads(p.read_text())["version"] == 4
    d = s.to_dict()
    for k in ("tire_wear", "tire_landings", "tire_locks", "tire_replacements"):
        del d[k]
    d["version"] = 2
    p.write_text(json.dumps(d))
    m = BrakeState.load(p)
    assert m.gamma == s.gamma and m.tire_wear == 0 and m.tire_landings == 0 and m.tire_replacements == 0
    for bad in ({"tire_wear": -0.1}, {"tire_wear": float("nan")}, {"tire_locks": 8}, {"tire_landings": "3"}):
        d = {**s.to_dict(), **bad}
        with pytest.raises(ValueError):
            BrakeState.from_dict(d)


# ---- wear-state control -----------------------------------------------------------------------
def test_wear_fraction_installs_a_consistent_mid_life_brake():
    env = AircraftBrakeEnv(scenario="medium_a/dry_asphalt", version=1)
    env.reset(seed=0, options={"wear_fraction": 0.5})
    b = env.brake_state
    cal = calibration()
    assert b.gamma == pytest.approx(0.5 * cal["gamma_f"]) and b.landings == round(0.5 * 303)
    assert b.tire_replacements == 0 and b.tire_wear == pytest.approx(b.landings / 250)
    assert b.energy == pytest.approx(b.landings * tire_calibration()["brake_energy_per_landing_J"])
    mu_mid = env.campaign.params[K.P_MUB]
    env.reset(seed=0, options={"wear_fraction": 0.9})
    assert env.brake_state.tire_replacements == 1
    mu_worn = env.campaign.params[K.P_MUB]
    env.reset(seed=0)
    mu_new = env.campaign.params[K.P_MUB]
    # same seed, same scatter: the mu_b level moves along its nominal trend with the wear
    trend = env.campaign.model.brake.mu_level
    assert mu_mid - mu_new == pytest.approx(trend(0.5) - trend(0.0), abs=1e-12)
    assert mu_worn - mu_new == pytest.approx(trend(0.9) - trend(0.0), abs=1e-12)
    for bad in (1.0, -0.1, float("nan"), "half", True):
        with pytest.raises(ValueError):
            env.reset(options={"wear_fraction": bad})
    with pytest.raises(ValueError, match="give one"):
        env.reset(options={"wear_fraction": 0.5, "brake_state": BrakeState()})


# ---- observation --------------------------------------------------------------------------------
def test_history_observation_is_the_last_k_samples_oldest_first():
    env = AircraftBrakeEnv(version=1)
    assert env.observation_space.shape == (5 * HISTORY_V1,) and env.observation_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    assert np.array_equal(obs, np.tile(obs[:5], HISTORY_V1))
    prev = obs
    for _ in range(6):
        obs, *_ = env.step(np.full(1, -0.8))
        assert np.array_equal(obs[:-5], prev[5:])
        assert np.array_equal(obs[-5:], env.campaign.obs)
        prev = obs
    # the newest sample is exactly v0's observation
    v0 = AircraftBrakeEnv(version=0, history=1, scenario="light/snow")
    v1 = AircraftBrakeEnv(version=1, history=3, scenario="light/snow")
    a, _ = v0.reset(seed=4)
    b, _ = v1.reset(seed=4)
    for _ in range(50):
        assert np.array_equal(a, b[-5:])
        a, *_ = v0.step(np.full(1, -0.7))
        b, *_ = v1.step(np.full(1, -0.7))
    with pytest.raises(ValueError):
        AircraftBrakeEnv(version=1, history=0)
    with pytest.raises(ValueError):
        AircraftBrakeEnv(version=2)


@pytest.mark.parametrize("cls", [SlipReferenceWrapper, ResidualPIDWrapper])
def test_pid_state_is_part_of_the_v1_wrapper_observation(cls):
    w = cls(AircraftBrakeEnv(version=1))
    assert w.observation_space.shape == (5 * HISTORY_V1 + 2,)
    obs, _ = w.reset(seed=0)
    assert obs[-2:].tolist() == [0.0, 0.0]
    for _ in range(30):
        obs, *_ = w.step(np.zeros(1))
    assert obs[-2] != 0.0 and w.observation_space.contains(obs)
    assert obs[-2] == pytest.approx(np.clip(w._c[0], -1, 1))
    # v0 keeps its observation
    assert cls(AircraftBrakeEnv()).observation_space.shape == (5,)


def test_pid_policy_reads_the_newest_sample_of_a_history():
    env = AircraftBrakeEnv(version=1, scenario="heavy/wet_asphalt")
    v0 = AircraftBrakeEnv(version=1, history=1, scenario="heavy/wet_asphalt")
    a = fly(env, PIDPolicy(), seed=2)[3]["landing"]
    b = fly(v0, PIDPolicy(), seed=2)[3]["landing"]
    assert a["stopping_distance_m"] == b["stopping_distance_m"] and a["stopped"]


# ---- determinism ----------------------------------------------------------------------------------
def test_v1_vector_env_is_bit_identical_to_single_envs_with_random_scenarios():
    n, steps = 3, 1500
    venv = AircraftBrakeVectorEnv(n, version=1)
    envs = [AircraftBrakeEnv(version=1) for _ in range(n)]
    vo, _ = venv.reset(seed=11)
    so = [e.reset(seed=11 + i)[0] for i, e in enumerate(envs)]
    assert np.array_equal(vo, np.stack(so))
    rng = np.random.default_rng(0)
    pending = [False] * n
    for _ in range(steps):
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        vo, vr, vte, vtr, _ = venv.step(a)
        for i, e in enumerate(envs):
            if pending[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                pending[i] = False
            else:
                o, r, te, tr, _ = e.step(a[i])
                pending[i] = te or tr
            assert np.array_equal(vo[i], o) and vr[i] == r and vte[i] == te and vtr[i] == tr
    assert venv.scenarios == [e.scenario.name for e in envs]


def test_v1_pickle_round_trip_continues_bit_for_bit():
    env = AircraftBrakeEnv(version=1, scenario="heavy/wet_concrete")
    env.reset(seed=5)
    for _ in range(200):
        env.step(np.full(1, -0.6))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(400):
        a = env.step(np.full(1, -0.5))
        b = clone.step(np.full(1, -0.5))
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        if a[2] or a[3]:
            break


# ---- scenario distributions and splits -------------------------------------------------------------
def test_training_scenarios_are_between_the_sets_and_never_a_test_scenario():
    split = get_split("v1")
    rng = np.random.default_rng(0)
    test = {(r.th1, r.th2, r.th3) for r in RUNWAYS}
    masses = {c.mass for c in brake_env.CONFIGS}
    fams = []
    for _ in range(3000):
        sc = split.draw(rng)
        assert (sc.runway.th1, sc.runway.th2, sc.runway.th3) not in test and sc.config.mass not in masses
        assert 2800 <= sc.config.mass <= 4450 and 49 <= sc.config.touchdown_speed <= 61
        fams.append(family_of(sc.runway.name))
    # equal time share: episode frequency x PID landing time is about the same for every family
    t = tire_calibration()["pid_landing_time_s"]
    share = {f: fams.count(f) / len(fams) * t[f] for f in FAMILY_NAMES}
    mean = np.mean(list(share.values()))
    assert all(abs(v / mean - 1) < 0.35 for v in share.values()), share
    assert fams.count("ice") < fams.count("dry_asphalt") / 5  # ice landings are long: drawn rarely


def test_holdout_keeps_families_and_configurations_out_of_training():
    split = ScenarioSplit("mine", holdout=("wet_cobblestone", "heavy"))
    env = AircraftBrakeEnv(version=1, split=split)
    env.reset(seed=0)
    for _ in range(400):
        env.campaign.begin_landing(env.np_random)
        sc = env.scenario
        assert family_of(sc.runway.name) != "wet_cobblestone" and "wet_cobblestone" not in sc.runway.name
        assert sc.config.mass < 0.5 * (3300 + 4450) and sc.config.payload_class != 2
    assert split.is_held_out(brake_env.get_scenario("heavy/dry_asphalt"))
    assert split.is_held_out(brake_env.get_scenario("light/wet_cobblestone"))
    assert not split.is_held_out(brake_env.get_scenario("light/dry_asphalt"))
    assert len(split.test_scenarios()) == 32


def test_split_errors_are_clear():
    for bad in ({"holdout": ("mud",)}, {"holdout": "ice"}, {"holdout": FAMILY_NAMES}, {"weighting": "size"}):
        with pytest.raises(ValueError):
            ScenarioSplit("x", **bad)
    with pytest.raises(ValueError, match="unknown split"):
        get_split("v9")
    with pytest.raises(ValueError):
        AircraftBrakeEnv(version=1, split="nope")
    with pytest.raises(ValueError):
        ScenarioDistribution(time_share=(("ice", -1.0),))
    assert set(SPLITS) >= {"paper32", "v1", "v1-unseen-runways", "v1-unseen-heavy", "v1-mass-ends"}


def test_mass_ends_split_draws_the_ends_of_the_mass_range_twice_as_often():
    """v1-mass-ends: the same draws as v1 (family, runway, one uniform number for the mass), the mass
    through the arcsine law: each tenth of the range at either end gets 20.5 % of the landings."""
    from brake_env.params import SCENARIO_NAMES

    out = {}
    for name in ("v1", "v1-mass-ends"):
        rng = np.random.default_rng(3)
        draws = [get_split(name).draw(rng) for _ in range(20000)]
        m = np.array([d.config.mass for d in draws])
        out[name] = (np.mean(m > 4450 - 165), np.mean(m < 2800 + 165), [d.runway.name for d in draws[:50]])
        assert m.min() >= 2800 and m.max() <= 4450 and not {d.name for d in draws} & set(SCENARIO_NAMES)
    assert out["v1"][0] == pytest.approx(0.10, abs=0.01) and out["v1"][1] == pytest.approx(0.10, abs=0.01)
    assert out["v1-mass-ends"][0] == pytest.approx(0.205, abs=0.01)
    assert out["v1-mass-ends"][1] == pytest.approx(0.205, abs=0.01)
    assert out["v1"][2] == out["v1-mass-ends"][2]  # (the runways drawn are the same)
    with pytest.raises(ValueError, match="mass_shape"):
        ScenarioDistribution(mass_shape="heavy")


def test_paper32_split_on_v1_trains_on_the_fixed_pool():
    env = AircraftBrakeEnv(version=1, split="paper32")
    names = {env.reset(seed=s)[1]["scenario"] for s in range(40)}
    assert names <= set(brake_env.SCENARIO_NAMES) and len(names) > 10


# ---- conventions -------------------------------------------------------------------------------------
@pytest.mark.parametrize("wrap", [None, SlipReferenceWrapper, ResidualPIDWrapper, "hums"])
def test_check_env_is_clean_for_v1_and_every_wrapper(wrap):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    from monitor import HUMSWrapper

    def make():
        env = gym.make("brake_env/AircraftBrake-v1").unwrapped
        if wrap == "hums":
            return HUMSWrapper(env, health_obs=True)
        return env if wrap is None else wrap(env)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(make(), skip_render_check=True)
        sb3_check_env(make())
    notice = "is different from the unwrapped version"  # gymnasium's notice for every wrapper
    msgs = [str(w.message) for w in caught if notice not in str(w.message) and "nopython" not in str(w.message)]
    assert msgs == []


def test_v1_is_registered_with_its_defaults():
    env = gym.make("brake_env/AircraftBrake-v1")
    base = env.unwrapped
    assert base.version == 1 and base.history == HISTORY_V1 and base.split.name == "v1" and base.sim == SIM_V1
    v0 = gym.make("brake_env/AircraftBrake-v0").unwrapped
    assert v0.version == 0 and v0.history == 1 and v0.split is None
    venv = gym.make_vec("brake_env/AircraftBrake-v1", num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.single_observation_space.shape == (5 * HISTORY_V1,)


# ---- the tools on v1 -----------------------------------------------------------------------------
def test_brake_eval_wear_and_split(tmp_path, capsys):
    from train.cli.eval import main

    out = tmp_path / "e.json"
    args = ["--policy", "pid", "--scenarios", "light/dry_asphalt,heavy/wet_cobblestone", "--wear", "0,0.9"]
    assert main([*args, "--split", "v1-unseen-runways", "--json", str(out), "--no-progress"]) == 0
    doc = json.loads(out.read_text())
    assert [r["wear_fraction"] for r in doc["records"]] == [0.0, 0.0, 0.9, 0.9]
    assert [r["held_out"] for r in doc["records"]] == [False, True, False, True]
    assert set(doc["summary"]["by_wear"]) == {"0.0", "0.9"}
    worn, new = doc["records"][2], doc["records"][0]
    assert worn["life_used_pct"] != new["life_used_pct"] and "tire_life_used_pct" in new
    for bad in ("1.2", "x", "-0.1"):
        with pytest.raises(SystemExit) as e:
            main(["--policy", "pid", "--wear", bad])
        assert e.value.code == 2
    assert "--wear" in capsys.readouterr().err


def test_a_model_runs_on_the_env_it_was_trained_on(tmp_path, capsys):
    from train.cli.eval import main as eval_main
    from train.cli.train import main as train_main
    from train.policies import load_policy

    out = tmp_path / "m"
    assert train_main(["--action-mode", "direct", "--timesteps", "256", "--n-envs", "2", "--out", str(out),
                       "--scenarios", "light/dry_asphalt", "--no-progress"]) == 0  # fmt: skip
    meta = json.loads((out / "model.json").read_text())
    assert meta["env"] == "v1" and meta["history"] == 4 and meta["split"] == "v1" and meta["normalize"] is True
    pol = load_policy(str(out / "model.zip"))
    assert pol.env == "v1" and pol.make_env().observation_space.shape == (20,)
    with pytest.raises(ValueError, match="contradicts"):
        load_policy(str(out / "model.zip"), env="v0")
    with pytest.raises(SystemExit) as e:
        eval_main(["--policy", str(out / "model.zip"), "--env", "v0", "--scenarios", "light/ice"])
    assert e.value.code == 2 and "contradicts" in capsys.readouterr().err
    # a model trained before v1 existed (no "env" in its metadata) is a v0 model
    meta.pop("env")
    meta.pop("history")
    (out / "model.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="shape"):
        load_policy(str(out / "model.zip"))


def test_seeds_report_rows(tmp_path):
    from train.reports.seeds import report_rows

    rows = report_rows([], (0.0, 0.5))
    assert [r["wear"] for r in rows] == ["0", "0.5"] and rows[0]["n_stopped"] == 32


def test_sb3_adapter_on_v1_stacks_history_and_final_observations():
    from train.sb3_vec import BrakeSB3VecEnv

    venv = BrakeSB3VecEnv(2, seed=0, version=1, scenario="light/dry_asphalt")
    obs = venv.reset()
    assert obs.shape == (2, 20) and np.array_equal(obs[0], np.tile(obs[0, :5], 4))
    single = AircraftBrakeEnv(version=1, scenario="light/dry_asphalt")
    so, _ = single.reset(seed=0)
    assert np.array_equal(obs[0], so)
    for _ in range(5000):
        a = np.full((2, 1), 0.0, np.float32)
        obs, rew, done, infos = venv.step(a)
        so, r, te, tr, info = single.step(a[0])
        if done[0]:
            assert te and np.array_equal(infos[0]["terminal_observation"], so)
            assert infos[0]["landing"]["end_reason"] == info["landing"]["end_reason"]
            assert np.array_equal(obs[0], np.tile(obs[0, :5], 4))  # the next landing's first stack
            break
        assert np.array_equal(obs[0], so) and rew[0] == np.float32(r)
    else:
        raise AssertionError("the landing did not end")


def test_remaining_life_wear_pricing_scales_only_the_wear_term_by_the_life_left():
    """wear_pricing="remaining": the same landing's brake-wear term times gamma_f / (gamma_f - gamma_0),
    every other term, the trajectory and the wear unchanged; the vector env prices as the single env."""
    from brake_env.params import WEAR_PRICE_CAP, remaining_life_price

    out = {}
    for pricing in ("fixed", "remaining"):
        env = AircraftBrakeEnv(scenario="light/wet_asphalt", version=1, wear_pricing=pricing)
        out[pricing] = fly(env, PIDPolicy(), seed=5, options={"wear_fraction": 0.75})[3]["landing"]
    f, r = out["fixed"]["reward_terms"], out["remaining"]["reward_terms"]
    assert r["brake_wear"] == pytest.approx(4.0 * f["brake_wear"], rel=1e-6)  # 1 / (1 - 0.75)
    assert {k: v for k, v in r.items() if k != "brake_wear"} == {k: v for k, v in f.items() if k != "brake_wear"}
    assert out["remaining"]["wear_gamma"] == out["fixed"]["wear_gamma"]
    assert remaining_life_price(0.0, 1.0) == 1.0 and remaining_life_price(0.999, 1.0) == WEAR_PRICE_CAP
    venv = AircraftBrakeVectorEnv(1, version=1, scenario="light/wet_asphalt", wear_pricing="remaining")
    venv.reset(seed=5, options={"wear_fraction": 0.75})
    assert venv.envs[0].campaign.params[K.P_WWEAR] == pytest.approx(0.2 * 4.0)
    with pytest.raises(ValueError, match="wear_pricing"):
        AircraftBrakeEnv(version=1, wear_pricing="linear")
