"""Fuzzing the env and asserting its invariants (``brake fuzz --steps N``).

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

Then ``--fault-specs K`` random fault specs (:func:`fuzz_faults`): one to three faults of
random names (now and then an unknown one), random fields with magnitudes within and far
beyond their documented ranges (and NaN, inf, strings, lists, booleans, keys given twice), as
text, JSON, dicts or profile files (some naming themselves). Invariant: **a clear error or a
valid result, and the env stays usable**: parsing gives a ``FaultSet`` or a one-line
``ValueError``; installing it (``gym.make``, a reset option mid-landing, a saved brake) gives a
working env or a one-line ``ValueError`` that changed nothing; a landing under it (through
:class:`~monitor.wrappers.HUMSWrapper`, and on the PID fast path through the HUMS pipeline)
ends with finite observations inside the space and a monitor report (valid, or a sensor-fault
flag, or invalid with its reason), and the env resets and flies on, with the faults and
without them.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from brake_env.params import SCENARIOS, SIM_V1, SimulationParams
from brake_env.vector import AircraftBrakeVectorEnv
from brake_env.wear import BrakeState

ENV_IDS = ("brake_env/AircraftBrake-v0", "brake_env/AircraftBrake-v1")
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


_FIELDS = (
    "bias", "gain", "rate", "probability", "amplitude", "factor", "loss", "delay", "pressure", "change",
    "max_change", "multiplier", "mu_drop_per_landing", "mu_drop_max", "onset_time", "patches",
)  # fmt: skip
_TYPICAL = {
    "bias": (-1e5, 1e5), "gain": (0.0, 10.0), "rate": (-0.5, 0.5), "probability": (0.0, 1.0),
    "amplitude": (0.0, 1e6), "factor": (0.05, 1.0), "loss": (0.0, 1.0), "delay": (0.0, 0.3),
    "pressure": (0.0, 2e7), "change": (-0.9, 2.0), "max_change": (-0.9, 0.0), "multiplier": (1.0, 5.0),
    "mu_drop_per_landing": (0.0, 1.0), "mu_drop_max": (0.0, 1.0), "onset_time": (0.0, 5.0),
}  # fmt: skip
"""Magnitudes within or near every fault's documented range of that field (the ranges are the classes' checks;
extra_delay's up to 0.3 s: beyond the delay line of the default physics, refused at install)."""
_ODD_VALUES = (float("nan"), float("inf"), -float("inf"), "abc", True, None, [1.0], {"x": 1}, 1e308, -1e308, 10**30)


def _random_value(rng: np.random.Generator, field: str, name: str = ""):
    """A value for ``field`` of fault ``name``: mostly a number within or far beyond its documented range."""
    from brake_env.faults import SENSOR_LIMITS
    from brake_env.params import RUNWAYS

    u = rng.random()
    if u < 0.04:
        return _ODD_VALUES[rng.integers(len(_ODD_VALUES))]
    if field == "patches":
        names = [r.name for r in RUNWAYS] + ["lava"]
        k = int(rng.integers(0, 5))
        xs = np.sort(rng.uniform(-50, 400, k)) if rng.random() < 0.8 else rng.uniform(-50, 400, k)
        pairs = [[float(round(x, 1)), names[rng.integers(len(names))]] for x in xs]
        return pairs if rng.random() < 0.5 else ";".join(f"{x}/{r}" for x, r in pairs)
    if field in ("onset_landing", "end_landing"):
        return int(rng.choice([1, 1, 1, 2, 0, -3, 10**8])) if rng.random() < 0.9 else 1.5
    lo, hi = _TYPICAL[field]
    sensor = name.split("_")[0]
    if field in ("bias", "rate", "amplitude") and sensor in SENSOR_LIMITS:  # (the sensor's own range)
        lo, hi = (0.0 if field == "amplitude" else -SENSOR_LIMITS[sensor]), SENSOR_LIMITS[sensor]
    if u < 0.8:  # within the documented range
        return float(rng.uniform(lo, hi))
    return float(rng.choice([-1.0, 1.0]) * max(abs(lo), abs(hi)) * 10 ** rng.uniform(0, 10))  # beyond it


def random_fault_spec(rng: np.random.Generator, folder) -> object:
    """A random fault spec (text, JSON text, dicts or ``@file``) for :func:`fuzz_faults`."""
    import json
    from dataclasses import fields
    from pathlib import Path

    from brake_env.faults import FAULT_NAMES, FAULTS

    items = []
    for _ in range(int(rng.integers(1, 3))):
        name = FAULT_NAMES[rng.integers(len(FAULT_NAMES))] if rng.random() < 0.97 else "no_such_fault"
        d: dict = {"name": name}
        own = [f.name for f in fields(FAULTS[name][0]) if f.name in _FIELDS] if name in FAULTS else []
        keys = [k for k in own if rng.random() < 0.5]  # (each of its own fields, or not)
        if rng.random() < 0.15:  # a field it does not take
            keys.append(_FIELDS[rng.integers(len(_FIELDS))])
        for key in keys:
            d[key] = _random_value(rng, key, name)
        if rng.random() < 0.7:  # mostly acting on the first landing
            d.setdefault("onset_landing", 1)
        if rng.random() < 0.1:
            d["end_landing"] = _random_value(rng, "end_landing")
        items.append(d)
    form = rng.random()
    if form < 0.4:  # text: NAME:key=value,... joined by +
        parts = []
        for d in items:
            kv = [f"{k}={v}" for k, v in d.items() if k != "name" and not isinstance(v, (list, dict))]
            if kv and rng.random() < 0.1:
                kv.append(kv[0])  # a key given twice
            parts.append(d["name"] + (":" + ",".join(kv) if kv else ""))
        return "+".join(parts)
    if form < 0.6:
        return json.dumps(items)
    if form < 0.85:
        return items
    path = Path(folder) / f"profile{int(rng.integers(1 << 30))}.json"
    doc = items + ([f"@{path}"] if rng.random() < 0.2 else [])  # (some name themselves)
    path.write_text(json.dumps(doc))
    return f"@{path}"


def _clear_error(exc: BaseException, spec, what: str) -> None:
    if not isinstance(exc, ValueError) or not str(exc).strip() or "\n" in str(exc):
        raise InvariantError(f"{what} {spec!r}: not a one-line ValueError: {type(exc).__name__}: {exc}") from exc


def fuzz_faults(n: int, seed: int = 0, max_time: float = 6.0, version: int = 1) -> dict:
    """``n`` random fault specs, parsed, installed and flown on the env ``version`` (see the module
    docstring); returns counts. Raises :class:`InvariantError`."""
    import tempfile
    from dataclasses import replace

    import gymnasium as gym

    from baselines.fastpath import simulate_landing
    from baselines.lifetime import new_life
    from baselines.pid import PIDPolicy
    from brake_env.faults import parse_faults
    from brake_env.wear import BrakeState
    from monitor import HUMSPipeline
    from monitor.wrappers import HUMSWrapper

    rng = np.random.default_rng(seed)
    sim = replace(SIM_V1 if version else SimulationParams(), max_time=max_time)
    counts = {"specs": 0, "rejected": 0, "refused_installs": 0, "landings": 0, "sensor_faults": 0, "invalid": 0}
    pid = PIDPolicy()

    def fly(env, spec, what) -> None:
        try:
            _fly(env, spec, what)
        except InvariantError:
            raise
        except Exception as exc:  # noqa: BLE001 (the invariant: a landing under valid faults never raises)
            raise InvariantError(f"{what} {spec!r}: {type(exc).__name__}: {exc}") from exc

    def _fly(env, spec, what) -> None:
        obs, _ = env.reset()
        pid.reset()
        done = False
        while not done:
            obs, r, te, tr, info = env.step(pid(obs))
            done = te or tr
            if not (np.isfinite(obs).all() and env.observation_space.contains(obs) and np.isfinite(r)):
                raise InvariantError(f"{what} {spec!r}: observation or reward not finite / outside the space")
        h = info["hums"]
        if not (h["valid"] or h["invalid_reason"]):
            raise InvariantError(f"{what} {spec!r}: an invalid report without its reason")
        counts["landings"] += 1
        counts["sensor_faults"] += bool(h["sensor_fault"])
        counts["invalid"] += not h["valid"]

    with tempfile.TemporaryDirectory() as folder:
        for _ in range(n):
            spec = random_fault_spec(rng, folder)
            counts["specs"] += 1
            try:
                fs = parse_faults(spec)
            except Exception as exc:  # noqa: BLE001 (the invariant: only a one-line ValueError)
                _clear_error(exc, spec, "parsing")
                counts["rejected"] += 1
                continue
            how = int(rng.integers(3))
            env = HUMSWrapper(gym.make(ENV_IDS[version], scenario="medium_a/wet_asphalt", sim=sim))
            env.reset(seed=int(rng.integers(1 << 31)))
            env.step(env.action_space.sample())  # a running landing: a refused install must not book it
            before = env.unwrapped.brake_state
            try:
                if how == 0:
                    env = HUMSWrapper(gym.make(ENV_IDS[version], scenario="medium_a/wet_asphalt", sim=sim, faults=fs))
                    env.reset(seed=0)
                elif how == 1:  # (now and then with the faulty profile: accelerated_wear cannot join it)
                    env.reset(options={"faults": fs, **({"profile": "faulty"} if rng.random() < 0.2 else {})})
                else:
                    worn = BrakeState.at_wear_fraction(float(rng.uniform(0.0, 0.95)))  # (past default onsets too)
                    env.reset(options={"brake_state": replace(worn, faults=fs.spec)})
            except Exception as exc:  # noqa: BLE001
                _clear_error(exc, spec, "installing")
                if env.unwrapped.brake_state != before or not env.unwrapped.campaign.in_landing:
                    raise InvariantError(f"installing {spec!r}: a refused install changed the brake") from exc
                counts["refused_installs"] += 1
                fly(env, spec, "after a refused install of")
                continue
            for _ in range(2):
                fly(env, spec, "flying")
            env.reset(options={"faults": None})
            fly(env, spec, "after clearing")
            camp, lrng = new_life("nominal", 0, sim=sim, faults=fs)  # the PID fast path and the pipeline
            try:
                res = simulate_landing(camp, lrng, None, record=True)
                HUMSPipeline(on_invalid="raise").process(res, res.summary["scenario"])
            except Exception as exc:  # noqa: BLE001
                raise InvariantError(f"the fast path under {spec!r}: {type(exc).__name__}: {exc}") from exc
    return counts
