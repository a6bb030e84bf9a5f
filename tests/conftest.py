import json
import os
import warnings

import pytest
from mutations import apply_mutation

import brake_env  # noqa: F401  (registers the env)

pytest_plugins = ["schedule"]  # longest tests first across the xdist workers (tests/schedule.py)

# tools/mutation_check.py runs the suite once per entry of mutations.MUTATIONS with this set
if os.environ.get("BRAKE_MUTATION"):
    apply_mutation(os.environ["BRAKE_MUTATION"])


@pytest.fixture(scope="session", autouse=True)
def sb3_log_folder(tmp_path_factory):
    """The tests' own SB3 models learn without a logger of their own: SB3 then makes a folder per
    ``learn`` (``/tmp/SB3-<date>``, empty), here one folder under pytest's temporary root instead.
    (The kit's trainings give their models a logger without outputs: ``train.algos.no_log_folder``.)"""
    os.environ.setdefault("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3_logs")))
    yield


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield caught
    # gym.make of v0 warns that v1 exists: the kit keeps v0 on purpose (reproducible v0 results)
    ignored = ("nopython", "AircraftBrake-v0 is out of date")
    msgs = [str(w.message) for w in caught if not any(i in str(w.message) for i in ignored)]
    assert msgs == [], msgs


@pytest.fixture(scope="session")
def pid_eval(tmp_path_factory):
    """``brake-eval --policy pid --scenarios all --seed 0`` run once: (JSON document, printed table)."""
    import contextlib
    import io

    from train.cli.eval import main

    d = tmp_path_factory.mktemp("pid_eval")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = main(["--policy", "pid", "--scenarios", "all", "--seed", "0", "--json", str(d / "pid.json"),
                   "--csv", str(d / "pid.csv"), "--no-progress"])  # fmt: skip
    assert rc == 0
    return json.loads((d / "pid.json").read_text()), out.getvalue(), d / "pid.csv"


@pytest.fixture
def flown(monkeypatch):
    """The name of every scenario any env in this process begins a landing on (the guard of the
    validation protocol: no training, selection or tuning path flies a test scenario)."""
    from brake_env.landing import BrakeCampaign

    names: list[str] = []
    begin = BrakeCampaign._begin_landing

    def spy(self, rng, scenario):
        obs = begin(self, rng, scenario)
        names.append(self.scenario.name)
        return obs

    monkeypatch.setattr(BrakeCampaign, "_begin_landing", spy)
    return names
