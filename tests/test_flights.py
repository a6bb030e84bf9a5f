"""The flight engine (train.flights): every path gives the single env's landings bit for bit, and
no module outside it (and the loops still to move into it) steps an env in a loop of its own."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from train.flights import Flight, fly, fly_each, path
from train.policies import as_policy, load_policy

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ["light/dry_asphalt", "heavy/wet_asphalt", "medium_a/snow"]


def _reference(pol, flights):
    """Each flight in a fresh single env of the policy, one step at a time."""
    out = []
    for f in flights:
        env = pol.make_env()
        obs, _ = env.reset(seed=f.seed, options=f.options or None)
        pol.reset()
        while True:
            obs, _, te, tr, info = env.step(pol(obs))
            if te or tr:
                break
        out.append(info["landing"])
        env.close()
    return out


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], dict):
            _same(a[k], b[k])
        else:
            assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k


def _tanh(obs):
    return np.tanh(obs[:, :1] - 0.5)


class _Lanes:
    """A batched policy whose reset takes the mask of the lanes that start (runs in one batch)."""

    def reset(self, mask):
        pass

    def __call__(self, obs):
        return _tanh(obs)


@pytest.mark.parametrize(
    "make,want",
    [(lambda: as_policy(_tanh), "vector"), (lambda: as_policy(_Lanes()), "vector"), (lambda: load_policy("pid"),
      "sequential"), (lambda: as_policy(_tanh, action_mode="slip"), "lockstep")],
    ids=["batch", "masked-reset", "pid", "slip-lockstep"],
)  # fmt: skip
@pytest.mark.parametrize("wear", [0.0, 0.6])
def test_every_path_is_the_single_env_bit_for_bit(make, want, wear):
    pol = make()
    opts = {"wear_fraction": wear} if wear else {}
    flights = [Flight(s, {"scenario": sc, **opts}) for s, sc in zip((3, 11, 12), SCENARIOS, strict=True)]
    assert path(pol, flights) == want
    got = fly(pol, flights)
    for a, b in zip(got, _reference(pol, flights), strict=True):
        _same(a, b)


def test_mixed_options_leave_the_vector_path_and_agree():
    pol = as_policy(_tanh)
    flights = [Flight(1, {"scenario": SCENARIOS[0]}), Flight(1, {"scenario": SCENARIOS[0], "wear_fraction": 0.5})]
    assert path(pol, flights) == "lockstep"
    for a, b in zip(fly(pol, flights), _reference(pol, flights), strict=True):
        _same(a, b)
    assert path(pol, [Flight(1)]) == "lockstep"  # (no scenario: the env's own draw, single envs)


def test_fly_each_sees_every_step():
    pol = load_policy("pid")
    env = pol.make_env()
    seen = []
    ((_, land),) = fly_each(env, pol, [Flight(0, {"scenario": SCENARIOS[0]})], lambda e, ended: seen.append(ended))
    assert seen[-1] and not any(seen[:-1])
    assert len(seen) == round(land["stopping_time_s"] / env.unwrapped.sim.control_period)


# the loops not yet moved into the engine: campaigns of landings on wearing brakes (datasets, lives),
# the SB3 VecEnv validation passes, the fuzzer's hostile actions, the timing loops of the speed benchmark
# and the sensor fit's excitation; a new loop anywhere else fails here
NOT_YET = {
    "train/dataset/landings.py", "train/policy_lifetime.py", "train/validation.py", "train/fuzzing.py",
    "train/speed/envs.py", "train/speed/learning.py", "train/speed/lives.py", "train/fit/sensors.py",
    "train/lagrangian.py", "train/sb3_vec.py",
}  # fmt: skip


def _loop_steps(tree) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, (ast.While, ast.For)):
            for sub in ast.walk(node):
                if (isinstance(sub, ast.Call) and isinstance(sub.func, ast.Attribute)
                        and sub.func.attr in ("step", "step_wait")):  # fmt: skip
                    return True
    return False


def test_only_the_engine_steps_an_env_in_a_loop():
    offenders = []
    for p in sorted((ROOT / "train").rglob("*.py")):
        rel = p.relative_to(ROOT).as_posix()
        if rel == "train/flights.py" or rel in NOT_YET:
            continue
        if _loop_steps(ast.parse(p.read_text())):
            offenders.append(rel)
    assert offenders == []
