"""Batched vector env: API, autoreset and bit-for-bit equivalence with the single env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, VectorEnv

import brake_env
from brake_env import kernels as K
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SimulationParams
from brake_env.vector import AircraftBrakeVectorEnv
from brake_env.wear import BrakeState, calibration

# 3 s landings (300 control steps) cross a 256-row noise block and end by time limit or earlier
SHORT = SimulationParams(max_time=3.0)


def make_vec(num_envs, **kw):
    return gym.make_vec(brake_env.ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kw)


def actions_for(T, K_, seed=0):
    """A mix of hard braking (locks), light braking (time limits) and random actions."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.0, 0.3, (T, K_, 1)).astype(np.float32)
    a[:, ::3] = -0.8
    a[T // 3 :, 1::4] = 1.0
    return a


def run_vector(venv, acts, seed, options=None):
    obs, info = venv.reset(seed=seed, options=options)
    assert info["_cost"].all() and not info["cost"].any()
    O, R, TE, TR, C = [obs], [], [], [], []
    for a in acts:
        o, r, te, tr, info = venv.step(a)
        O.append(o)
        R.append(r)
        TE.append(te)
        TR.append(tr)
        C.append(info["cost"])
    return np.array(O), np.array(R), np.array(TE), np.array(TR), np.array(C)


def run_single(env, acts_i, seed, options=None):
    """The single env under Gymnasium's NEXT_STEP autoreset convention."""
    obs, _ = env.reset(seed=seed, options=options)
    O, R, TE, TR, C = [obs], [], [], [], []
    done = False
    for a in acts_i:
        if done:
            obs, info = env.reset()
            r, te, tr = 0.0, False, False
        else:
            obs, r, te, tr, info = env.step(a)
        done = te or tr
        O.append(obs)
        R.append(r)
        TE.append(te)
        TR.append(tr)
        C.append(info["cost"])
    return np.array(O), np.array(R), np.array(TE), np.array(TR), np.array(C)


def test_make_vec_returns_batched_env():
    venv = make_vec(3)
    assert isinstance(venv, VectorEnv)
    assert isinstance(venv.unwrapped, AircraftBrakeVectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape == (3, K.N_OBS)
    assert venv.action_space.shape == (3, 1)
    obs, info = venv.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (3, 5)
    assert info["_scenario"].all() and info["landing_number"].tolist() == [1, 1, 1]
    o, r, te, tr, info = venv.step(np.zeros((3, 1), np.float32))
    assert o.shape == (3, 5) and r.dtype == np.float64 and te.dtype == np.bool_ and tr.dtype == np.bool_
    assert venv.observation_space.contains(o)


@pytest.mark.parametrize("parallel", [False, True])
def test_bit_equal_to_single_env_across_landings(parallel):
    """Same seeds and actions: sub-env i == single env reset(seed=s+i), reset() after each end."""
    n, T, seed = 6, 1300, 123
    acts = actions_for(T, n)
    venv = make_vec(n, sim=SHORT, parallel=parallel)
    O, R, TE, TR, C = run_vector(venv, acts, seed)
    assert (TE | TR).sum(axis=0).min() >= 3, "each sub-env should fly several landings"
    assert TE.any() and TR.any() and (C >= 1.0).any() and ((C > 0) & (C < 1)).any()  # (locks, high slip)
    for i in range(n):
        env = AircraftBrakeEnv(sim=SHORT)
        o, r, te, tr, c = run_single(env, acts[:, i], seed + i)
        np.testing.assert_array_equal(O[:, i], o)
        np.testing.assert_array_equal(R[:, i], r)
        np.testing.assert_array_equal(C[:, i], c)  # the safety cost too, bit for bit
        np.testing.assert_array_equal(TE[:, i], te)
        np.testing.assert_array_equal(TR[:, i], tr)
        # wear carried across autoresets, identically; the full kernel state too
        assert venv.unwrapped.envs[i].brake_state == env.brake_state
        np.testing.assert_array_equal(venv.unwrapped.S[i], env.campaign.state)


def test_bit_equal_per_env_scenario_profile_and_end_of_life():
    """Per-sub-env scenario/profile lists; a nearly worn brake reaches end of life and is replaced."""
    n, T, seed = 3, 700, 5
    scen = ["heavy/dry_asphalt", None, ("light", "wet_asphalt")]
    prof = ["nominal", "faulty", "nominal"]
    gf = calibration()["gamma_f"]
    worn = BrakeState(gamma=gf * (1 - 2e-4), profile="nominal")
    acts = np.full((T, n, 1), 0.2, np.float32)
    venv = make_vec(n, sim=SHORT, scenario=scen, profile=prof)
    O, R, TE, TR, C = run_vector(venv, acts, seed, options={"brake_state": worn})
    for i in range(n):
        env = AircraftBrakeEnv(sim=SHORT, scenario=scen[i], profile=prof[i])
        o, r, te, tr, c = run_single(env, acts[:, i], seed + i, options={"brake_state": worn})
        np.testing.assert_array_equal(C[:, i], c)
        np.testing.assert_array_equal(O[:, i], o)
        np.testing.assert_array_equal(R[:, i], r)
        assert venv.unwrapped.envs[i].brake_state == env.brake_state
        assert env.brake_state.gamma < worn.gamma, "the worn brake must have been replaced"


def test_infos_dict_of_arrays_and_summaries():
    n = 4
    venv = make_vec(n, sim=SimulationParams(max_time=0.3))
    venv.reset(seed=1)
    a = np.full((n, 1), -1.0, np.float32)
    ended_seen = reset_seen = False
    for _ in range(35):
        o, r, te, tr, info = venv.step(a)
        if "_landing" in info:
            m = info["_landing"]
            assert (m == (te | tr)).all()
            assert (info["end_reason"][m] == "time_limit").all()
            assert np.isfinite(info["landing"]["stopping_distance_m"][m]).all()
            assert info["landing"]["_return"][m].all()
            assert info["brake_state"]["landings"][m].min() >= 1
            ended_seen = True
        if "_landing_number" in info:
            m = info["_landing_number"]
            assert (r[m] == 0.0).all() and not (te[m] | tr[m]).any()
            assert (info["landing_number"][m] == 2).all()
            reset_seen = True
    assert ended_seen and reset_seen


def test_summary_return_matches_sum_of_rewards():
    n = 3
    venv = make_vec(n, sim=SHORT)
    venv.reset(seed=3)
    rets = np.zeros(n)
    a = np.full((n, 1), 0.1, np.float32)
    done_any = False
    for _ in range(320):
        o, r, te, tr, info = venv.step(a)
        rets += r
        if "_landing" in info:
            m = info["_landing"]
            np.testing.assert_array_equal(info["landing"]["return"][m], rets[m])
            rets[m] = 0.0
            done_any = True
    assert done_any


def test_same_step_autoreset():
    """SAME_STEP: the terminal step returns the reset obs; final_obs/final_info hold the terminal ones."""
    n, T, seed = 3, 200, 11
    sim = SimulationParams(max_time=0.5)
    acts = actions_for(T, n, seed=2)
    same = AircraftBrakeVectorEnv(n, sim=sim, autoreset_mode=AutoresetMode.SAME_STEP)
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    envs = [AircraftBrakeEnv(sim=sim) for _ in range(n)]
    obs, _ = same.reset(seed=seed)
    for i, e in enumerate(envs):
        np.testing.assert_array_equal(obs[i], e.reset(seed=seed + i)[0])
    n_done = 0
    for t in range(T):
        o, r, te, tr, info = same.step(acts[t])
        d = te | tr
        for i, e in enumerate(envs):
            so, sr, ste, strn, sinfo = e.step(acts[t, i])
            assert (sr, ste, strn, sinfo["cost"]) == (r[i], te[i], tr[i], info["cost"][i])
            if ste or strn:
                np.testing.assert_array_equal(info["final_obs"][i], so)
                assert info["final_info"]["landing"]["return"][i] == sinfo["landing"]["return"]
                so, _ = e.reset()
                n_done += 1
            np.testing.assert_array_equal(o[i], so)
        if d.any():
            assert (info["_final_obs"] == d).all() and (info["final_info"]["_landing"] == d).all()
            assert (info["_landing_number"] == d).all()
    assert n_done >= 3


def test_reset_mask_and_seeding():
    n = 4
    venv = make_vec(n)
    o1, _ = venv.reset(seed=9)
    o2, _ = make_vec(n).reset(seed=9)
    np.testing.assert_array_equal(o1, o2)
    o3, _ = make_vec(n).reset(seed=[9, 10, 11, 12])
    np.testing.assert_array_equal(o1, o3)
    single, _ = AircraftBrakeEnv().reset(seed=11)
    np.testing.assert_array_equal(o1[2], single)
    for _ in range(5):
        venv.step(np.zeros((n, 1), np.float32))
    before, *_ = venv.step(np.zeros((n, 1), np.float32))
    mask = np.array([False, True, False, True])
    o, info = venv.reset(seed=9, options={"reset_mask": mask})
    np.testing.assert_array_equal(o[mask], o1[mask])
    np.testing.assert_array_equal(o[~mask], before[~mask])
    assert (info["_scenario"] == mask).all()
    with pytest.raises(ValueError):
        venv.reset(options={"reset_mask": np.ones(3, bool)})


def test_invalid_actions():
    venv = make_vec(2)
    venv.reset(seed=0)
    bad = np.array([[0.0], [np.nan]], np.float32)
    state = venv.unwrapped.S.copy()
    with pytest.raises(ValueError):
        venv.step(bad)
    np.testing.assert_array_equal(venv.unwrapped.S, state)
    with pytest.raises(ValueError):
        venv.step(np.zeros((3, 1), np.float32))
    # out of range is clipped like the single env
    o, *_ = venv.step(np.array([[5.0], [-7.0]], np.float32))
    assert o[0, K.OBS_ACTION] == 1.0 and o[1, K.OBS_ACTION] == -1.0
    with pytest.raises(RuntimeError):
        AircraftBrakeVectorEnv(2).step(np.zeros((2, 1)))


def test_record_episode_statistics():
    n = 3
    venv = gym.wrappers.vector.RecordEpisodeStatistics(make_vec(n, sim=SimulationParams(max_time=0.2)))
    venv.reset(seed=0)
    rets = np.zeros(n)
    got = 0
    for _ in range(50):
        o, r, te, tr, info = venv.step(np.full((n, 1), -1.0, np.float32))
        rets += r
        if "_episode" in info:
            m = info["_episode"]
            np.testing.assert_allclose(info["episode"]["r"][m], rets[m])
            assert (info["episode"]["l"][m] == 20).all()
            np.testing.assert_array_equal(info["episode"]["r"][m], info["landing"]["return"][m])
            rets[m] = 0.0
            got += m.sum()
    assert got >= 2 * n
    assert len(venv.return_queue) == got


def test_true_state_info_vectorized():
    n = 2
    venv = make_vec(n, true_state_info=True)
    _, info = venv.reset(seed=4)
    single = AircraftBrakeEnv(true_state_info=True)
    _, sinfo = single.reset(seed=5)
    assert info["true_state"]["speed_mps"][1] == sinfo["true_state"]["speed_mps"]
    _, _, _, _, info = venv.step(np.zeros((n, 1), np.float32))
    _, _, _, _, sinfo = single.step(np.zeros(1, np.float32))
    for k, v in sinfo["true_state"].items():
        assert info["true_state"][k][1] == v, k


def test_batched_infos_match_gymnasium_add_info():
    """The vector env's batched info builder gives what VectorEnv._add_info gives, env by env."""
    n = 5
    venv = AircraftBrakeVectorEnv(n, sim=SimulationParams(max_time=0.05))
    venv.reset(seed=0)
    checked = 0
    for mode in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        venv.autoreset_mode = mode
        for _ in range(6):
            ended, end_infos, resets, reset_infos, final_obs = venv.step_core(np.zeros((n, 1), np.float32))
            if not ended:
                continue
            assert venv.envs[ended[0]].brake_state.to_dict() == end_infos[0]["brake_state"]
            groups = [(resets, reset_infos)]
            if mode is AutoresetMode.SAME_STEP:
                finals = [{"final_obs": o, "final_info": d} for o, d in zip(final_obs, end_infos, strict=True)]
                groups.insert(0, (ended, finals))
            else:
                groups.insert(0, (ended, end_infos))
            ours, ref = {}, {}
            for idx, dicts in groups:
                ours = venv._add_infos(ours, idx, dicts)
                for i, d in zip(idx, dicts, strict=True):
                    ref = venv._add_info(ref, d, i)
            _assert_info_equal(ours, ref)
            checked += 1
    assert checked == 2


def _assert_info_equal(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):
            _assert_info_equal(a[k], b[k])
        else:
            assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
            if a[k].dtype == object:
                for x, y in zip(a[k], b[k], strict=True):
                    np.testing.assert_array_equal(x, y)
            else:
                np.testing.assert_array_equal(a[k], b[k])


def test_parked_sub_env_waits_and_measurements_are_the_single_envs():
    from gymnasium.vector import AutoresetMode

    from brake_env.env import AircraftBrakeEnv
    from brake_env.vector import AircraftBrakeVectorEnv

    v = AircraftBrakeVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED)
    v.reset(seed=[4, 5])
    single = AircraftBrakeEnv()
    single.reset(seed=5)
    v.park(0)
    state0 = v.S[0].copy()
    a = np.full((2, 1), 0.4, np.float32)
    for _ in range(5):
        v.step(a)
        single.step(a[1])
        assert np.array_equal(v.measurements[1], single.campaign.last_measurement)
    assert np.array_equal(v.S[0], state0)  # parked: not stepped
    v.reset(seed=[6, None], options={"reset_mask": np.array([True, False])})
    v.step(a)
    assert not np.array_equal(v.S[0], state0) and v.active.all()
    with pytest.raises(ValueError):
        v.park(2)


def test_pickle_restores_the_last_steps_flags_also_from_an_older_pickle():
    """The kernel writes terminated/truncated; a vector env pickled before it kept them gets them
    back from the status (the same as the step returned)."""
    import pickle

    venv = make_vec(4, sim=SHORT)
    venv.reset(seed=5)
    for a in actions_for(600, 4):
        _, _, te, tr, _ = venv.step(a)
        if te.any():
            break
    assert te.any()
    u = venv.unwrapped
    fresh = pickle.loads(pickle.dumps(u))
    np.testing.assert_array_equal(fresh._flags, np.stack([te, tr]))
    old = AircraftBrakeVectorEnv.__new__(AircraftBrakeVectorEnv)
    state = dict(u.__dict__)
    del state["_flags"]
    old.__setstate__(state)
    np.testing.assert_array_equal(old._flags, np.stack([te, tr]))
