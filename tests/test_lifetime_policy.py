"""brake-lifetime --policy: a brake life under any controller, through the env with HUMSWrapper."""

import json

import numpy as np
import pytest

from train.lifetime import main as lifetime_main
from train.lifetime import run_lifetime_with_hums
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
