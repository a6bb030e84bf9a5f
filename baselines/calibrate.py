"""Produce the calibration constants in ``brake_env/data/calibration.json``.

* ``gamma_f`` (spec 4): the end-of-life Archard threshold such that a nominal
  brake, landed on random scenarios of the 32-scenario pool with the reference
  PID, lasts ``target_nominal_life`` = 303 landings on average (paper 4.2).
  Iteration gamma_f <- gamma_f 303 / L_mean (the mu_b trend, hence the PID's
  pressures and the wear per landing, depend on gamma/gamma_f, so the life is
  only nearly proportional to gamma_f).
* ``faulty.wear_multiplier`` (spec 4, paper 4.3): the wear-rate factor after
  the onset (landing 50) such that the faulty brake lasts 154 landings on
  average: multiplier <- multiplier (L_mean - onset)/(154 - onset).

The faulty mu_b drop (per landing and cap, ``DEFAULT_FAULT``) is an assumed
model input, not fitted here: 0.012 per landing after onset, capped at 0.06, so
that the fault is detectable within a few landings (0.006 left windows
unflagged after the first flag while the drop ramped).

Run ``brake fit calibrate`` (or ``python -m baselines.calibrate``); ``--check``
compares against the shipped file instead of writing it: every number to a relative tolerance of
1e-9 (:mod:`brake_env.reproduce`: other CPUs round in the last bits), the rest exactly.

``brake fit task`` produces the v1 task constants in ``brake_env/data/task.json``
(:mod:`brake_env.tire`), from ``TASK_LIVES`` nominal PID lives on the 32-scenario pool:

* ``tire_energy_per_landing_J``: the mean tire slip energy per landing (the tire wear law's
  E_ref: a tire lasts ``TIRE_LIFE_LANDINGS`` = 250 such landings; the v1 reward's tire unit);
* ``brake_energy_per_landing_J``: the mean brake energy per landing (the energy of a brake
  installed part-way through its life, ``options={"wear_fraction": w}``);
* ``pid_landing_time_s``: the mean landing time per runway family (the v1 sampler's
  equal-time-share weights).
"""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from brake_env import cli
from brake_env.files import atomic_write_text, read_json_file
from brake_env.reproduce import FIT_RTOL, check, rtol_text
from brake_env.wear import DegradationProfile

from .lifetime import iter_lifetime
from .lockstep import Life, life_lengths

TARGET_NOMINAL = 303
TARGET_FAULTY = 154
ONSET = 50
DEFAULT_FAULT = {"mu_drop_per_landing": 0.012, "mu_drop_max": 0.06}
CHECK_RTOL = FIT_RTOL
"""``--check``'s relative tolerance on every number (the rest must match exactly)."""


def _cal_path() -> Path:
    return Path(str(resources.files("brake_env").joinpath("data/calibration.json")))


def calibrate_gamma_f(seeds: list[int], iters: int = 4, gamma_f: float = 1.6e11, verbose: bool = True) -> float:
    """Iterate gamma_f <- gamma_f * 303 / mean nominal life (see the module docstring)."""
    for it in range(iters):
        lives = life_lengths([Life("nominal", s, gamma_f=gamma_f) for s in seeds])
        mean = float(np.mean(lives))
        new = gamma_f * TARGET_NOMINAL / mean
        if verbose:
            print(f"gamma_f iteration {it}: {gamma_f:.6e} (mean life {mean:.1f}) -> {new:.6e}", file=sys.stderr)
        gamma_f = new
    return gamma_f


def calibrate_fault(
    seeds: list[int], gamma_f: float, fault: dict, mult: float = 2.5, iters: int = 4, verbose: bool = True
) -> float:
    """Iterate the faulty wear multiplier towards a mean life of 154 landings."""
    for it in range(iters):
        prof = DegradationProfile("faulty", ONSET, mult, fault["mu_drop_per_landing"], fault["mu_drop_max"])
        lives = life_lengths([Life("faulty", s, gamma_f=gamma_f, degradation=prof) for s in seeds])
        mean = float(np.mean(lives))
        new = mult * (mean - ONSET) / (TARGET_FAULTY - ONSET)
        if verbose:
            print(f"fault multiplier iteration {it}: {mult:.4f} (mean life {mean:.1f}) -> {new:.4f}", file=sys.stderr)
        mult = new
    return mult


def compute(seeds: list[int], fault: dict | None = None) -> dict:
    fault = dict(fault or DEFAULT_FAULT)
    gamma_f = calibrate_gamma_f(seeds)
    mult = calibrate_fault(seeds, gamma_f, fault)
    prof = DegradationProfile("faulty", ONSET, mult, fault["mu_drop_per_landing"], fault["mu_drop_max"])
    nominal = life_lengths([Life("nominal", s, gamma_f=gamma_f) for s in seeds])
    faulty = life_lengths([Life("faulty", s, gamma_f=gamma_f, degradation=prof) for s in seeds])
    return {
        "format": "aircraft-brake-gym/calibration",
        "version": 1,
        "produced_by": "brake-calibrate (baselines/calibrate.py)",
        "seeds": seeds,
        "target_nominal_life": TARGET_NOMINAL,
        "target_faulty_life": TARGET_FAULTY,
        "gamma_f": gamma_f,
        "faulty": {"onset_landing": ONSET, "wear_multiplier": mult, **fault},
        "check": {
            "nominal_life_mean": float(np.mean(nominal)),
            "nominal_life_std": float(np.std(nominal)),
            "faulty_life_mean": float(np.mean(faulty)),
            "faulty_life_std": float(np.std(faulty)),
        },
    }


TASK_SEEDS = (1000, 1001, 1002, 1003)
"""The nominal lives of the task calibration (about 1,200 landings)."""


def compute_task(seeds: tuple[int, ...] = TASK_SEEDS) -> dict:
    """The v1 task constants (see the module docstring), from nominal PID lives."""
    from brake_env.splits import FAMILY_NAMES, family_of
    from brake_env.tire import TIRE_LIFE_LANDINGS, calibration_override

    provisional = {"tire_life_landings": TIRE_LIFE_LANDINGS, "tire_energy_per_landing_J": 1.0}
    tire, brake, times = [], [], {f: [] for f in FAMILY_NAMES}
    with calibration_override(provisional):  # only the energies are used: they do not depend on it
        for seed in seeds:
            for summ, _ in iter_lifetime("nominal", seed):
                tire.append(summ["tire_energy_J"])
                brake.append(summ["brake_energy_J"])
                times[family_of(summ["runway"])].append(summ["stopping_time_s"])
    from brake_env.params import SCENARIOS

    return {
        "format": "aircraft-brake-gym/task-calibration",
        "version": 1,
        "produced_by": "brake-calibrate --task (baselines/calibrate.py)",
        "seeds": list(seeds),
        "tire_life_landings": TIRE_LIFE_LANDINGS,
        "tire_energy_per_landing_J": float(np.mean(tire)),
        "brake_energy_per_landing_J": float(np.mean(brake)),
        "pid_landing_time_s": {f: float(np.mean(t)) for f, t in times.items()},
        "check": {
            "landings": len(tire),
            "landings_per_family": {f: len(t) for f, t in times.items()},
            "scenarios": len(SCENARIOS),
        },
    }


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake fit calibrate", __doc__)
    ap.add_argument("--seeds", type=cli.positive_int, default=16, help="lifetimes per estimate (seeds 1000..)")
    ap.add_argument("--out", type=cli.output_file, default=None, help="output path (default: the shipped file)")
    ap.add_argument(
        "--check",
        action="store_true",
        help=f"compare with the shipped file, write nothing: exit 1 unless every number agrees to a relative "
        f"tolerance of {rtol_text(CHECK_RTOL)} and the rest exactly",
    )
    ap.add_argument(
        "--task", action="store_true", help="the v1 task constants (brake_env/data/task.json) instead of the brake's"
    )
    return cli.run(ap, _run, argv)


def _check(path: Path, res: dict, what: str) -> int:
    """``--check``: the shipped file against the fresh ``res`` (:func:`brake_env.reproduce.check`)."""
    try:
        shipped = read_json_file(path, what)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    return check(shipped, json.loads(json.dumps(res)), CHECK_RTOL, what, str(path))


def _task_path() -> Path:
    return Path(str(resources.files("brake_env").joinpath("data/task.json")))


def _run_task(args) -> int:
    res = compute_task()
    if args.check:
        return _check(_task_path(), res, "task calibration")
    text = json.dumps(res, indent=2) + "\n"
    atomic_write_text(args.out or _task_path(), text)
    print(text)
    return 0


def _run(args) -> int:
    if args.task:
        return _run_task(args)
    seeds = list(range(1000, 1000 + args.seeds))
    res = compute(seeds)
    text = json.dumps(res, indent=2) + "\n"
    if args.check:
        return _check(_cal_path(), res, "brake calibration")
    out = args.out or _cal_path()
    atomic_write_text(out, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
