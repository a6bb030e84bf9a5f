"""The vector env's reset options and actions (issue 21, items 15 and 16)."""

from __future__ import annotations

import copy
from fractions import Fraction

import numpy as np
import pytest

from brake_env.env import AircraftBrakeEnv
from brake_env.faults import parse_faults
from brake_env.vector import AircraftBrakeVectorEnv

FAULTS = ["pressure_loss", "wheel_bias:bias=-3", "mu_step:change=-0.2"]


def _state(v: AircraftBrakeVectorEnv):
    """Everything a reset may change, per sub-env."""
    return (
        v.S.copy(),
        v.P.copy(),
        v.obs.copy(),
        v.row.copy(),
        [copy.deepcopy(e.campaign.brake) for e in v.envs],
        [e.campaign.faults for e in v.envs],
        [e.profile_name for e in v.envs],
        [e.np_random.bit_generator.state for e in v.envs],
        v.scenarios,
    )


def _same(a, b) -> bool:
    for x, y in zip(a, b, strict=True):
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y):
                return False
        elif x != y:
            return False
    return True


def test_reset_faults_list_is_one_per_sub_env_like_the_constructor():
    n = len(FAULTS)
    built = AircraftBrakeVectorEnv(n, faults=FAULTS)
    built.reset(seed=3)
    v = AircraftBrakeVectorEnv(n)
    v.reset(seed=3, options={"faults": FAULTS})
    for i, spec in enumerate(FAULTS):
        want = parse_faults(spec)
        assert v.envs[i].campaign.faults == want == built.envs[i].campaign.faults
        single = AircraftBrakeEnv(faults=spec)
        o, _ = single.reset(seed=3 + i)
        assert np.array_equal(o, v.observations()[i])
    # shared: a FaultSet, its spec string or a tuple go to every sub-env
    both = parse_faults("+".join(FAULTS[:2]))
    for shared in (both, both.spec, tuple(FAULTS[:2])):
        v.reset(options={"faults": shared})
        assert all(e.campaign.faults == both for e in v.envs)
    # a list with another length than num_envs is an error, as in the constructor
    with pytest.raises(ValueError, match="num_envs=3"):
        v.reset(options={"faults": FAULTS[:2]})
    with pytest.raises(ValueError, match="num_envs=3"):
        AircraftBrakeVectorEnv(n, faults=FAULTS[:2])


def test_reset_list_options_are_per_sub_env_also_with_a_mask():
    v = AircraftBrakeVectorEnv(3)
    v.reset(seed=0)
    scen = ["light/ice", "heavy/dry_asphalt", "medium_a/wet_asphalt"]
    v.reset(options={"scenario": scen, "profile": ["nominal", "faulty", "nominal"], "wear_fraction": [0.1, 0.5, 0.8]})
    assert v.scenarios == scen
    assert [e.profile_name for e in v.envs] == ["nominal", "faulty", "nominal"]
    mask = np.array([False, True, False])
    v.reset(options={"reset_mask": mask, "scenario": ["light/ice", "light/dry_asphalt", "heavy/ice"]})
    assert v.scenarios == ["light/ice", "light/dry_asphalt", "medium_a/wet_asphalt"]
    v.reset(options={"scenario": ("light", "ice")})  # a tuple is one scenario, shared
    assert v.scenarios == ["light/ice"] * 3


@pytest.mark.parametrize(
    "options",
    [
        {"faults": ["pressure_loss", "no_such_fault", "pressure_loss"]},
        {"faults": ["pressure_loss", "pressure_loss:bogus=1", None]},
        {"scenario": ["light/ice", "light/nowhere", "light/ice"]},
        {"profile": ["nominal", "nominal", "broken"]},
        {"wear_fraction": [0.2, 1.5, 0.2]},
        {"wear_fraction": [0.2, 0.3, "x"]},
        {"brake_state": [None, {"format": "nonsense"}, None]},
        {"scenario": "light/ice", "unknown_key": 1},
        {"faults": "pressure_loss", "profile": ["nominal", "faulty", "nope"]},
    ],
)
def test_an_option_failing_for_one_sub_env_resets_none(options):
    """Sub-env 1 or 2 rejects its option after sub-env 0 would have accepted its own: nothing is reset."""
    v = AircraftBrakeVectorEnv(3)
    v.reset(seed=0)
    for _ in range(5):
        v.step(np.zeros(3))
    before = _state(v)
    with pytest.raises(ValueError):
        v.reset(options=options)
    assert _same(before, _state(v))
    with pytest.raises(ValueError):
        v.reset(seed=10, options={**options, "reset_mask": np.array([True, True, True])})
    assert _same(before, _state(v))
    # the batch still steps on, exactly as a copy that was never asked to reset
    twin = copy.deepcopy(v)
    o1 = v.step(np.full(3, 0.3))[0]
    o2 = twin.step(np.full(3, 0.3))[0]
    assert np.array_equal(o1, o2)


BAD_ACTIONS = [
    np.array([object()]),
    np.array(["0.5"]),
    np.array([b"0.5"]),
    np.array([1 + 0j]),
    np.array([None]),
    ["0.5"],
    [object()],
    "0.5",
    np.array(["a"], dtype=object),
    [[0.1], [0.2, 0.3]],
]


@pytest.mark.parametrize("action", BAD_ACTIONS, ids=range(len(BAD_ACTIONS)))
def test_non_numeric_action_fails_alike_in_single_and_vector_env(action):
    env = AircraftBrakeEnv()
    env.reset(seed=0)
    v = AircraftBrakeVectorEnv(1)
    v.reset(seed=0)
    with pytest.raises(Exception) as single:
        env.step(action)
    with pytest.raises(Exception) as vector:
        v.step(action)
    assert single.type is ValueError and vector.type is ValueError
    if np.asarray(action, dtype=object).size == 1:
        assert str(single.value) == str(vector.value)
    # neither stepped
    o, *_ = env.step(np.array([0.2], np.float32))
    ov, *_ = v.step(np.array([0.2], np.float32))
    assert np.array_equal(o, ov[0])


def test_numeric_actions_of_any_kind_are_accepted_alike():
    for action in (np.array([1], np.int64), np.array([True]), np.array([0.25], dtype=object), [Fraction(1, 4)], 0.25):
        env = AircraftBrakeEnv()
        env.reset(seed=0)
        v = AircraftBrakeVectorEnv(1)
        v.reset(seed=0)
        o, r, *_ = env.step(action)
        ov, rv, *_ = v.step(action if np.ndim(action) else [action])
        assert np.array_equal(o, ov[0]) and r == rv[0]


@pytest.mark.parametrize(
    "options",
    [
        {"faults": "accelerated_wear"},  # shared: fine for the nominal sub-env 0, not for the faulty 1
        {"faults": "accelerated_wear:multiplier=3", "scenario": "heavy/ice"},
        {"faults": ["mu_step", "accelerated_wear", None]},  # per sub-env: sub-env 1's is refused
        {"faults": ["accelerated_wear", "pressure_loss", "accelerated_wear"], "reset_mask": np.array([1, 0, 1], bool)},
    ],
)
def test_an_option_valid_for_sub_env_0_but_not_1_resets_none(options):
    """The validity of an option depends on the sub-env (the faulty profile already has a fault):
    sub-env 0 accepts it, a later one does not; no sub-env may be reset."""
    v = AircraftBrakeVectorEnv(3, profile=["nominal", "faulty", "faulty"])
    v.reset(seed=0)
    for _ in range(5):
        v.step(np.zeros(3))
    before = _state(v)
    with pytest.raises(ValueError, match="already has a fault"):
        v.reset(options=options)
    assert _same(before, _state(v))
    assert all(not e.campaign.faults for e in v.envs)
    twin = copy.deepcopy(v)
    assert np.array_equal(v.step(np.full(3, 0.3))[0], twin.step(np.full(3, 0.3))[0])


def test_sb3_adapter_options_are_per_sub_env_dicts():
    """SB3's options are one dict per sub-env: a list in it (two faults on one wheel) stays that
    sub-env's own, and sub-envs may differ (the adapter refused that before)."""
    from train.sb3_vec import BrakeSB3VecEnv

    a = BrakeSB3VecEnv(3, seed=0)
    two = ["pressure_loss", "mu_step"]
    a.set_options({"faults": two})  # the same dict for every sub-env
    a.reset()
    assert all(e.campaign.faults == parse_faults(two) for e in a.venv.envs)
    a.set_options([{"scenario": "light/ice"}, {"scenario": "heavy/ice"}, {"scenario": "light/snow"}])
    a.reset()
    assert a.venv.scenarios == ["light/ice", "heavy/ice", "light/snow"]
    a.set_options([{"scenario": "light/ice"}, {}, {}])
    with pytest.raises(ValueError, match="same keys"):
        a.reset()
