"""brake-lifetime --policy: a brake life under any controller, through the env with HUMSWrapper."""

import json

import numpy as np
import pytest
from life_cli import life_main as lifetime_main

from train.lives import run_lifetime_with_hums
from train.policy_lifetime import run_policy_lifetime


def test_pid_through_the_env_is_the_fast_path_lifetime():
    a = run_policy_lifetime("pid-env", "faulty", 3, max_landings=58)
    b = run_lifetime_with_hums("faulty", 3)
    for k in ("rul_true", "rul_est", "mu_b_true", "mu_b_est", "c_e_est", "flag", "scenario"):
        assert a[k] == b[k][:58], k
    assert a["flags"] == [f for f in b["flags"] if f <= 58]
    assert a["life_landings"] is None and a["landings_flown"] == 58 and a["landings_locked"] == 0


def test_a_locking_policy_is_reported_per_landing(tmp_path):
    out = tmp_path / "full.json"
    assert lifetime_main(["--policy", "full", "--max-landings", "4", "--json", str(out), "--no-progress"]) == 0
    r = json.loads(out.read_text())
    assert r["landings_flown"] == 4 and r["landings_locked"] == 4
    assert all(reason == "locked" for reason in r["end_reason"])
    assert r["mean_stopping_distance_m"] is None  # no landing stopped: no distance to average
    assert np.all(np.diff(r["rul_true"]) < 0)


def test_policy_lifetime_rejects_bad_arguments():
    with pytest.raises(ValueError):
        run_policy_lifetime("pid-env", "melting", 0)
    with pytest.raises(SystemExit):
        lifetime_main(["--policy", "telepathy", "--no-progress"])


def _same(a: dict, b: dict) -> bool:
    """Two life records equal but for their wall time (NaN equal to NaN: compared as JSON)."""
    strip = [json.dumps({k: v for k, v in r.items() if k != "elapsed_s"}, sort_keys=True) for r in (a, b)]
    return strip[0] == strip[1]


def test_lives_of_a_builtin_policy_in_lockstep_are_its_single_lives():
    from train.policy_lifetime import run_policy_lives

    lives = [("nominal", 3), ("faulty", 4, "pressure_bias"), ("nominal", 5)]
    got = dict(run_policy_lives("pid-env", lives, lanes=2, max_landings=4))
    for j, (profile, seed, *faults) in enumerate(lives):
        assert _same(
            got[j], run_policy_lifetime("pid-env", profile, seed, max_landings=4, faults=(faults or [None])[0])
        )


def test_sb3_lives_are_the_same_whatever_the_lanes():
    from train.policy_lifetime import run_policy_lives

    model = "models/ppo_direct.zip"
    lives = [("nominal", s) for s in (11, 12, 13, 14, 15, 16)]
    six = dict(run_policy_lives(model, lives, lanes=6, max_landings=1))
    one = dict(run_policy_lives(model, lives, lanes=1, max_landings=1))
    assert all(_same(six[j], one[j]) for j in range(6))  # (6 rows and 4 rows differed in the last bits)
    assert six[0]["policy"] == model and six[0]["landings_flown"] == 1
    # a run of fewer lives flies them as a longer run does
    (_, first), = run_policy_lives(model, lives[:1], lanes=6, max_landings=1)  # fmt: skip
    assert _same(first, six[0])
    # one lane, one-row predictions: run_policy_lifetime itself
    (_, alone), = run_policy_lives(model, lives[:1], lanes=1, max_landings=1, pad=False)  # fmt: skip
    assert _same(alone, run_policy_lifetime(model, "nominal", 11, max_landings=1))


def test_rows_independent_tells_a_batch_dependent_policy():
    from train.policy_lifetime import MIN_ROWS, rows_independent

    class Stub:
        def __init__(self, mix: bool):
            self.mix = mix

        def act_batch(self, obs, start):
            a = obs[:, :1] + (obs.mean() if self.mix else 0.0)  # mix: each row's action depends on the others
            return a.astype(np.float32)

    obs = np.random.default_rng(0).uniform(size=(2, 5)).astype(np.float32)
    assert rows_independent(Stub(False), obs) and not rows_independent(Stub(True), obs)
    assert MIN_ROWS >= 4


def test_monte_carlo_of_a_policy(tmp_path):
    from train.montecarlo import monte_carlo, policy_args

    pol = policy_args("pid-env", max_landings=2)
    log = tmp_path / "mc.lives.jsonl"
    mc = monte_carlo(1, 1, progress=False, log=log, policy=pol, lanes=2)
    assert mc["policy"] == pol and [x["group"] for x in mc["lives"]] == ["nominal", "faulty"]
    st = mc["stats"]["nominal"]
    assert st["lives_not_worn_out"] == 1 and st["life_mean"] is None and st["landings"] == 2
    assert st["landings_locked_frac"] == 0.0 and st["mean_stopping_distance_m"] > 100.0
    with pytest.raises(ValueError, match="other settings"):  # the log is this policy's
        monte_carlo(1, 1, progress=False, log=log, resume=True, policy=policy_args("zero", max_landings=2))
    # a fault from landing 1: no landing before its onset (the statistic is None, the table says "-")
    from train.montecarlo import markdown_table

    mc = monte_carlo(1, 1, progress=False, policy=pol, faults="pressure_bias", lanes=2)
    assert mc["stats"]["pressure_bias"]["rul_err_max_before_onset"] is None
    assert "| RUL error max before onset | - | - |" in markdown_table(mc)


def test_sb3_lives_in_the_vector_env_are_those_of_single_envs(monkeypatch):
    import train.policy_lifetime as pl

    model = "models/ppo_direct.zip"  # (direct mode, no env options: its lanes run in the vector env)
    lives = [("nominal", 21), ("faulty", 22, "wheel_bias"), ("nominal", 23)]  # (lane 0 takes the third life)
    vec = dict(pl.run_policy_lives(model, lives, lanes=2, max_landings=2))
    monkeypatch.setattr(pl, "_vector_ready", lambda pol: False)
    single = dict(pl.run_policy_lives(model, lives, lanes=2, max_landings=2))
    assert all(_same(vec[j], single[j]) for j in range(3))
    assert vec[1]["fault_names"] == ["wheel_bias"] and vec[2]["landings_flown"] == 2
