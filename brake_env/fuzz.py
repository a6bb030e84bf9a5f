"""``python -m brake_env.fuzz --steps N``: fuzz the env and assert its invariants.

Flies ``N`` env steps through the batched vector env over all 32 scenarios and
both degradation profiles (a sub-env per scenario and profile), each sub-env
driven by an action generator that changes every landing: uniform random,
bang-bang (full brake / release, switching at random instants), constant,
alternating +-1 every step, out-of-range values (clipped), and a few brakes
installed near their end of life so that wear-out and replacement happen.
Between steps it cuts random running landings short (``reset_mask``) and feeds
NaN/inf actions, which must raise ``ValueError`` and leave every state untouched.

After every step it asserts: observations finite and inside the observation
space, rewards finite, speeds >= 0, pressure in [0, P_max], slip in [-1, 1],
the brake's wear gamma never decreasing (until the brake is replaced), the
landing counters consistent (one more landing per landing end or
interruption, interrupted <= landings). Exit code 0 when all hold, 1 (with the
first violation) otherwise. All randomness comes from ``--seed``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import cli
from .params import SCENARIOS, SIM_V1, SimulationParams
from .vector import AircraftBrakeVectorEnv
from .wear import BrakeState

GENERATORS = ("random", "bang_bang", "constant", "alternating", "out_of_range")


class InvariantError(AssertionError):
    """An invariant of the env failed."""


def _check(ok, what: str, step: int) -> None:
    if not np.all(ok):
        raise InvariantError(f"step {step}: {what}")


def fuzz(steps: int, seed: int = 0, max_time: float = 60.0, progress: bool = False, version: int = 0) -> dict:
    """Run the fuzzer for at least ``steps`` env steps; returns counts. Raises :class:`InvariantError`.

    ``version`` 0 flies the 32 scenarios fixed, version 1 the v1 task (its reward, randomized
    training scenarios, history) and also checks that tire wear never decreases."""
    from dataclasses import replace

    rng = np.random.default_rng(seed)
    profiles = ["nominal", "faulty"]
    scen = [s.name for s in SCENARIOS for _ in profiles]
    prof = [p for _ in SCENARIOS for p in profiles]
    n = len(scen)
    sim = replace(SIM_V1 if version else SimulationParams(), max_time=max_time)
    venv = AircraftBrakeVectorEnv(
        n, scenario=None if version else scen, profile=prof, sim=sim, true_state_info=True, version=version
    )
    p_max = venv.envs[0].campaign.model.actuator.max_pressure
    space = venv.single_observation_space
    lo, hi = space.low.astype(np.float64), space.high.astype(np.float64)
    obs, info = venv.reset(seed=seed)
    # a few brakes near their end of life: wear-out and replacement happen within the run
    near = rng.random(n) < 0.25
    for i in np.flatnonzero(near):
        b = venv.envs[i].campaign.brake
        worn = BrakeState(gamma=0.995 * b.gamma_f, landings=300, energy=1e9, profile=b.profile)
        mask = np.zeros(n, np.bool_)
        mask[i] = True
        obs, info = venv.reset(options={"reset_mask": mask, "brake_state": worn})
    gen = rng.integers(len(GENERATORS), size=n)
    level = rng.uniform(-1, 1, n)
    switch = rng.random(n) < 0.5
    last_gamma = info["true_state"]["gamma"].copy()
    last_tire = np.array([b.tire_wear for b in venv.brake_states])
    landings = np.array([b.landings for b in venv.brake_states])
    counts = {"steps": 0, "landings": 0, "interrupted": 0, "replaced": 0, "bad_actions_rejected": 0}
    t0 = time.perf_counter()
    step = 0
    while counts["steps"] < steps:
        step += 1
        a = np.empty(n)
        for g, name in enumerate(GENERATORS):
            m = gen == g
            if not m.any():
                continue
            if name == "random":
                a[m] = rng.uniform(-1, 1, m.sum())
            elif name == "bang_bang":
                flip = m & (rng.random(n) < 0.05)
                switch[flip] = ~switch[flip]
                a[m] = np.where(switch[m], 1.0, -1.0)
            elif name == "constant":
                a[m] = level[m]
            elif name == "alternating":
                a[m] = 1.0 if step % 2 else -1.0
            else:
                a[m] = rng.uniform(-1e3, 1e3, m.sum())
        if step % 499 == 0:  # NaN/inf: rejected, nothing changes
            before = (venv.S.copy(), venv.row.copy(), [e.campaign.brake for e in venv.envs])
            bad = a.copy()
            bad[rng.integers(n)] = rng.choice([np.nan, np.inf, -np.inf])
            try:
                venv.step(bad.reshape(n, 1).astype(np.float32))
            except ValueError:
                counts["bad_actions_rejected"] += 1
            else:
                raise InvariantError(f"step {step}: a non-finite action was accepted")
            _check(np.array_equal(before[0], venv.S), "a rejected action changed the state", step)
            _check(np.array_equal(before[1], venv.row), "a rejected action consumed noise", step)
            _check(before[2] == [e.campaign.brake for e in venv.envs], "a rejected action changed a brake", step)
        obs, rew, te, tr, info = venv.step(a.reshape(n, 1).astype(np.float32))
        counts["steps"] += n
        ts = info["true_state"]
        _check(np.isfinite(obs).all(), "non-finite observation", step)
        _check((obs >= lo).all() and (obs <= hi).all(), "observation outside the observation space", step)
        _check(np.isfinite(rew).all(), "non-finite reward", step)
        _check(ts["speed_mps"] >= 0, "negative ground speed", step)
        _check(ts["wheel_speed_radps"] >= 0, "negative wheel speed", step)
        _check((ts["pressure_Pa"] >= 0) & (ts["pressure_Pa"] <= p_max), "pressure outside [0, P_max]", step)
        _check(np.abs(ts["slip"]) <= 1.0, "slip outside [-1, 1]", step)
        replaced = info.get("brake_replaced", np.zeros(n, bool)) & info.get("_brake_replaced", np.zeros(n, bool))
        g = ts["gamma"]
        _check((g >= last_gamma) | replaced, "brake wear decreased", step)
        tire = np.array([b.tire_wear for b in venv.brake_states])
        new_tire = np.array([e.campaign.tire_replaced for e in venv.envs])
        _check((tire >= last_tire) | new_tire | replaced, "tire wear decreased", step)
        last_tire = tire
        last_gamma = g.copy()
        now = np.array([b.landings for b in venv.brake_states])
        ended = te | tr
        _check((now == landings + ended) | replaced, "landing counter inconsistent", step)
        landings = now
        counts["landings"] += int(ended.sum())
        counts["replaced"] += int(replaced.sum())
        if "_brake_replaced" in info:  # new landing: new generator and level
            for i in np.flatnonzero(info["_brake_replaced"]):
                gen[i] = rng.integers(len(GENERATORS))
                level[i] = rng.uniform(-1, 1)
        if step % 211 == 0:  # cut random running landings short
            running = ~ended & np.array([not e._needs_reset for e in venv.envs])
            mask = running & (rng.random(n) < 0.1)
            if mask.any():
                _, rinfo = venv.reset(options={"reset_mask": mask})
                now = np.array([b.landings for b in venv.brake_states])
                rep = rinfo.get("brake_replaced", np.zeros(n, bool)) & rinfo.get("_brake_replaced", np.zeros(n, bool))
                _check((now[mask] == landings[mask] + 1) | rep[mask], "an interrupted landing was not counted", step)
                g = rinfo["true_state"]["gamma"]
                _check((g >= last_gamma) | rep, "an interruption decreased the wear", step)
                last_gamma, landings = g.copy(), now
                tire = np.array([b.tire_wear for b in venv.brake_states])
                _check((tire >= last_tire) | rep, "an interruption decreased the tire wear", step)
                last_tire = tire
                counts["interrupted"] += int(mask.sum())
        for b in venv.brake_states:
            if not (0 <= b.interrupted <= b.landings and b.gamma >= 0):
                raise InvariantError(f"step {step}: inconsistent brake state {b}")
        if progress and step % 2000 == 0:
            print(f"{counts['steps']:,} steps, {counts['landings']} landings", file=sys.stderr)
    counts["seconds"] = time.perf_counter() - t0
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("python -m brake_env.fuzz", __doc__)
    ap.add_argument("--steps", type=cli.positive_int, default=1_000_000, help="env steps (all sub-envs together)")
    cli.add_seed(ap, help="seed of every random choice")
    ap.add_argument("--max-time", type=float, default=60.0, help="landing time limit, s (short: more landings)")
    ap.add_argument("--progress", action="store_true", help="print progress to stderr")
    ap.add_argument("--version", type=int, choices=[0, 1], default=0, help="env version (1: the v1 task)")
    return cli.run(ap, _run, argv)


def _run(args) -> int:
    try:
        c = fuzz(args.steps, args.seed, args.max_time, args.progress, args.version)
    except InvariantError as exc:
        print(f"invariant violated: {exc}", file=sys.stderr)
        return 1
    print(
        f"{c['steps']:,} env steps, {c['landings']} landings ended, {c['interrupted']} cut short, "
        f"{c['replaced']} brakes replaced, {c['bad_actions_rejected']} non-finite actions rejected: "
        f"all invariants hold ({c['seconds']:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
