"""The flight engine: fly landings of a policy, each from a brake reset with its seed and options,
on the fastest path the policy allows, and return each landing's summary (``info["landing"]``).

A :class:`Flight` is one landing: ``reset(seed=seed, options=options)`` of a new brake (the
options: ``scenario``, ``profile``, ``wear_fraction``, ``brake_state``, ...), then steps until the
landing ends. :func:`fly` flies a plan of them:

* **vector**: a policy that predicts in batches (``Policy.act_batch``) in the direct action mode,
  without the HUMS observation, on flights that differ only in their scenario: all of them at once
  in the batched vector env (its compiled kernels), one batched prediction per control step;
  sub-env i is bit for bit the single env after ``reset(seed=seed_i, options=options_i)``, and its
  later (autoreset) landings are not flown further;
* **lockstep**: another batched policy (action-mode wrappers, the monitor): one single env per
  flight (the policy's own env), stepped together, one batched prediction per control step;
* **sequential**: a policy of one landing at a time (``reset()`` hook, the built-in controllers):
  one env, the flights one after the other (:func:`fly_one`; ``on_step`` sees every step, as a
  video does).

Every path gives the summaries the single env gives, bit for bit (``tests/test_flights.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from brake_env import ENV_IDS

from .policies import Policy

StepHook = Callable[[Any, bool], None]
"""``on_step(env, ended)``, called after every control step of a sequential flight (``ended``: the
landing's last step)."""


@dataclass(frozen=True)
class Flight:
    """One landing: the brake reset with ``seed`` and ``options`` (the env's reset options)."""

    seed: int | None = None
    options: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "options", dict(self.options or {}))


def fly_one(env, policy: Callable, flight: Flight, on_step: StepHook | None = None) -> dict[str, Any]:
    """One landing of ``policy`` (``obs -> action``, with a ``reset()`` called at its start) in
    ``env``; returns its summary."""
    obs, _ = env.reset(seed=flight.seed, options=flight.options or None)
    getattr(policy, "reset", lambda: None)()
    while True:
        obs, _, te, tr, info = env.step(policy(obs))
        if on_step is not None:
            on_step(env, bool(te or tr))
        if te or tr:
            return info["landing"]


def fly_each(env, policy: Callable, flights: Iterable[Flight], on_step: StepHook | None = None):
    """:func:`fly_one` for each flight in turn, in one env; yields ``(flight, summary)``."""
    for f in flights:
        yield f, fly_one(env, policy, f, on_step)


def path(pol: Policy, flights: Sequence[Flight]) -> str:
    """The path :func:`fly` takes for ``pol`` on ``flights``: ``vector``, ``lockstep`` or ``sequential``."""
    if pol.act_batch is None:
        return "sequential"
    shared = {tuple(sorted((k, repr(v)) for k, v in f.options.items() if k != "scenario")) for f in flights}
    if pol.action_mode == "direct" and not pol.env_kwargs.get("health_obs") and len(shared) == 1:
        if all("scenario" in f.options for f in flights):
            return "vector"
    return "lockstep"


def fly(
    pol: Policy, flights: Sequence[Flight], progress: Callable[[Iterable], Iterable] | None = None
) -> list[dict[str, Any]]:
    """Each flight's landing summary, in order, on the fastest path :func:`path` allows
    (``progress``: wraps the sequential path's flights, a progress bar)."""
    flights = list(flights)
    if not flights:
        return []
    how = path(pol, flights)
    if how == "vector":
        return _fly_vector(pol, flights)
    if how == "lockstep":
        return _fly_lockstep(pol, flights)
    env = pol.make_env()
    try:
        return [s for _, s in fly_each(env, pol, progress(flights) if progress else flights)]
    finally:
        env.close()


def _fly_vector(pol: Policy, flights: list[Flight]) -> list[dict[str, Any]]:
    import gymnasium as gym

    n = len(flights)
    options = {k: v for k, v in flights[0].options.items() if k not in ("scenario", "profile")}
    venv = gym.make_vec(
        ENV_IDS[pol.env],
        num_envs=n,
        vectorization_mode="vector_entry_point",
        scenario=[f.options["scenario"] for f in flights],
        profile=flights[0].options.get("profile", "nominal"),
        **pol.env_kwargs,
    )
    try:
        obs, _ = venv.reset(seed=[f.seed for f in flights], options=options or None)
        out: list[dict[str, Any] | None] = [None] * n
        start = np.ones(n, dtype=bool)
        while any(r is None for r in out):
            obs, _, te, tr, info = venv.step(pol.act_batch(obs, start))
            start = te | tr
            for i in np.flatnonzero(start):
                if out[i] is None:
                    out[i] = row(info["landing"], i)
    finally:
        venv.close()
    return out  # type: ignore[return-value]


def _fly_lockstep(pol: Policy, flights: list[Flight]) -> list[dict[str, Any]]:
    envs = [pol.make_env() for _ in flights]
    try:
        pairs = zip(envs, flights, strict=True)
        o = np.stack([e.reset(seed=f.seed, options=dict(f.options) or None)[0] for e, f in pairs])
        live = list(range(len(flights)))
        out: list[dict[str, Any] | None] = [None] * len(flights)
        start = np.ones(len(flights), dtype=bool)
        while live:
            act = pol.act_batch(o, start)
            start = np.zeros(len(flights), dtype=bool)
            for i in list(live):
                o_i, _, te, tr, info = envs[i].step(act[i])
                o[i] = o_i
                if te or tr:
                    out[i] = info["landing"]
                    live.remove(i)
    finally:
        for e in envs:
            e.close()
    return out  # type: ignore[return-value]


def row(d: dict[str, Any], i: int) -> dict[str, Any]:
    """Sub-env i's entry of a vector env's info dict (nested dicts included, ``_key`` masks dropped)."""
    return {k: row(v, i) if isinstance(v, dict) else v[i] for k, v in d.items() if not k.startswith("_")}
