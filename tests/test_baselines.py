import gymnasium as gym
import numpy as np
import pytest

from baselines import PIDPolicy, ResidualPIDWrapper, SlipReferenceWrapper
from brake_env import ENV_ID


def run(env, act, seed=0, scenario="medium_a/wet_asphalt"):
    obs, _ = env.reset(seed=seed, options={"scenario": scenario})
    seq = [obs]
    while True:
        obs, r, te, tr, info = env.step(act(obs))
        seq.append(obs)
        if te or tr:
            return np.array(seq), info


def test_residual_with_zero_action_is_exactly_the_pid():
    pid = PIDPolicy()
    a, ia = run(gym.make(ENV_ID), pid)
    b, ib = run(ResidualPIDWrapper(gym.make(ENV_ID)), lambda o: np.zeros(1, np.float32))
    assert np.array_equal(a, b) and ia["landing"] == ib["landing"]


def test_slip_reference_at_pid_reference_is_the_pid():
    env = SlipReferenceWrapper(gym.make(ENV_ID), slip_range=(0.0, 0.14))
    a, ia = run(env, lambda o: np.zeros(1, np.float32))  # midpoint = 0.07
    b, ib = run(gym.make(ENV_ID), PIDPolicy())
    assert np.array_equal(a, b)


def test_slip_reference_changes_the_tracked_slip():
    low = run(SlipReferenceWrapper(gym.make(ENV_ID)), lambda o: np.full(1, -0.8, np.float32))[1]["landing"]
    high = run(SlipReferenceWrapper(gym.make(ENV_ID)), lambda o: np.full(1, -0.3, np.float32))[1]["landing"]
    assert high["stopping_distance_m"] < low["stopping_distance_m"]


def test_wrappers_pass_check_env_and_reject_nan(no_warnings):
    from stable_baselines3.common.env_checker import check_env

    for w in (SlipReferenceWrapper(gym.make(ENV_ID)), ResidualPIDWrapper(gym.make(ENV_ID))):
        check_env(w)
        w.reset(seed=0)
        c = w._c.copy()
        with pytest.raises(ValueError, match="finite"):
            w.step(np.array([np.nan], np.float32))
        assert np.array_equal(c, w._c)


def test_wrapper_arguments_validated():
    with pytest.raises(ValueError):
        SlipReferenceWrapper(gym.make(ENV_ID), slip_range=(0.3, 0.1))
    with pytest.raises(ValueError):
        ResidualPIDWrapper(gym.make(ENV_ID), scale=-1)


def test_pid_policy_rejects_batched_obs():
    with pytest.raises(ValueError, match="shape"):
        PIDPolicy()(np.zeros((2, 5), np.float32))
