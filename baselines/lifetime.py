"""Run-to-failure: land one brake from new to end of life with the compiled PID."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from brake_env.landing import BrakeCampaign
from brake_env.params import ModelParams, SimulationParams
from brake_env.wear import BrakeState, profile

MAX_LANDINGS = 2000
"""Safety stop of a lifetime, landings: a brake not worn out by then (a fault that keeps the PID
from braking, such as a reference-speed sensor reading 3x) ends its life there, not worn out."""


def new_life(
    profile_name: str,
    seed: int,
    *,
    model: ModelParams | None = None,
    sim: SimulationParams | None = None,
    gamma_f: float | None = None,
    degradation=None,
    faults=None,
) -> tuple[BrakeCampaign, np.random.Generator]:
    """A new brake of ``profile_name`` (or ``degradation``) with ``faults`` and the generator of
    its life, ``np.random.default_rng(seed)``: where :func:`iter_lifetime` and the lockstep
    lives (:mod:`baselines.lockstep`) start."""
    from brake_env.faults import parse_faults

    fs = parse_faults(faults)
    prof = degradation or profile(profile_name)
    fs.degradation(prof)  # ValueError: a profile with its own fault and accelerated_wear
    brake = BrakeState.new(prof.name) if gamma_f is None else BrakeState(gamma_f=gamma_f, profile=prof.name)
    brake = replace(brake, faults=fs.spec)
    campaign = BrakeCampaign(model or ModelParams(), sim or SimulationParams(), brake, prof, faults=fs)
    return campaign, np.random.default_rng(seed)


def iter_lifetime(
    profile_name: str,
    seed: int,
    *,
    model: ModelParams | None = None,
    sim: SimulationParams | None = None,
    record: bool = False,
    gamma_f: float | None = None,
    degradation=None,
    faults=None,
) -> Iterator[tuple[dict[str, Any], Any]]:
    """Yield (summary, LandingResult) for each landing of one brake life.

    The scenario sequence is drawn from ``np.random.default_rng(seed)``, the
    same generator as all per-landing randoms, as a Gym env reset with ``seed``
    and then reset without a seed would do. ``faults``: a :mod:`brake_env.faults` spec. A life
    stops after :data:`MAX_LANDINGS` landings even if the brake is not worn out (the last summary's
    ``end_of_life`` is then False).
    """
    from baselines.fastpath import simulate_landing

    campaign, rng = new_life(
        profile_name, seed, model=model, sim=sim, gamma_f=gamma_f, degradation=degradation, faults=faults
    )
    while not campaign.brake.worn_out and campaign.brake.landings < MAX_LANDINGS:
        res = simulate_landing(campaign, rng, None, record=record)
        yield res.summary, res


def lifetime_length(profile_name: str, seed: int, **kw) -> int:
    """Landings until end of life; ``RuntimeError`` for a brake not worn out after :data:`MAX_LANDINGS`."""
    n, last = 0, None
    for last, _ in iter_lifetime(profile_name, seed, **kw):  # noqa: B007 (the last landing's summary)
        n += 1
    if last is not None and not last["end_of_life"]:
        raise RuntimeError(f"brake not worn out after {MAX_LANDINGS} landings")
    return n


def run_lifetime(
    profile_name: str, seed: int, on_landing: Callable[[dict[str, Any]], None] | None = None, **kw
) -> list[dict[str, Any]]:
    """All landing summaries of one life."""
    out = []
    for summ, _ in iter_lifetime(profile_name, seed, **kw):
        out.append(summ)
        if on_landing:
            on_landing(summ)
    return out
