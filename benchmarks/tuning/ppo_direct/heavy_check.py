"""The study's heavy-end check: a direct-current model on the heaviest aircraft of the training
distribution, on every runway family's own Burckhardt set.

The edge set (``train.validation.edge_check``) draws its aircraft over the whole mass range, so
the heaviest (the range ends at 4,450 kg) are as rare there as in training. This check flies, for
each model, 12 aircraft per family with masses drawn in [4300, 4450) kg (never 4450 itself; the
touchdown speed and payload class as the training distribution makes them) at reset seeds
400000 + 100 k + j (k the family's place in friction order; neither a validation, edge nor test
seed), each on the family's own set at the validation's three wears: 288 landings, never a test
scenario.

    python benchmarks/tuning/ppo_direct/heavy_check.py benchmarks/ppo_direct/seed0/best/model.zip [...]

prints one line per model: the usable rate and the scenarios of the failed landings.
``--mass LOW HIGH`` flies another mass band (the payload class is that of the band's Table 1
configuration, as the training distribution makes it), ``--runway drawn`` the drawn friction
curve instead of the family's own set, ``--seed-base`` other reset seeds (the corner study's
judge sets: 500000 and 600000, see ``corner_study.md``).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

SEED_BASE = 400_000
LOW, HIGH = 4300.0, 4450.0


def heavy_landings(
    per_family: int = 12,
    low: float = LOW,
    high: float = HIGH,
    runway: str = "own",
    seed_base: int = SEED_BASE,
) -> tuple[list, list[int]]:
    """(scenarios, reset seeds) of the check: masses in [low, high) kg, each family's own set
    (``runway="own"``) or the drawn curve (``"drawn"``)."""
    from brake_env.params import CONFIGS, RUNWAYS, SCENARIO_NAMES, AircraftConfig
    from brake_env.splits import FRICTION_ORDER, get_split

    if runway not in ("own", "drawn"):
        raise ValueError(f"runway must be 'own' or 'drawn', not {runway!r}")
    masses = [c.mass for c in CONFIGS]
    if not masses[0] <= low < high <= masses[-1]:
        raise ValueError(f"the mass band [{low}, {high}) must lie in [{masses[0]}, {masses[-1]}] kg")
    dist = get_split("v1").train_distribution()
    mids = [0.5 * (a + b) for a, b in zip(masses[:-1], masses[1:], strict=True)]
    scen, seeds = [], []
    for k, fam in enumerate(FRICTION_ORDER):
        own = next(r for r in RUNWAYS if r.name == fam)
        for j in range(per_family):
            seed = seed_base + 100 * k + j
            rng = np.random.default_rng(seed)
            sc = dist.draw(rng, family=fam)
            m = low + (high - low) * float(rng.random())
            v = float(np.interp(m, masses, [c.touchdown_speed for c in CONFIGS]))
            band = CONFIGS[int(np.searchsorted(mids, m))]
            config = AircraftConfig(f"m{m:.0f}", m, v, band.payload_class)
            scen.append(dataclasses.replace(sc, config=config, runway=own if runway == "own" else sc.runway))
            seeds.append(seed)
    assert not {s.name for s in scen} & set(SCENARIO_NAMES)
    return scen, seeds


def fly(model: str, per_family: int = 12, **band) -> tuple[float, list[str]]:
    """(usable rate, failed scenarios) of ``model`` on the check's landings."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from train.policies import load_policy
    from train.validation import VALIDATION_WEAR, _fly_reset, score, validation_vec_env

    pol = load_policy(model)
    scen, seeds = heavy_landings(per_family, **band)
    n = len(scen)
    settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
    venv = validation_vec_env(settings, n)  # the policy normalizes itself
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    base._seeds = [seeds[j] for _ in VALIDATION_WEAR for j in range(n)]
    base.set_options([{"wear_fraction": w, "scenario": scen[j]} for w in VALIDATION_WEAR for j in range(n)])
    try:
        lands = _fly_reset(lambda o, st, start: (pol.act_batch(o, start), None), venv, venv.reset())
    finally:
        venv.close()
    return score(lands)["usable_rate"], [x["scenario"] for x in lands if x["locked"] or not x["stopped"]]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--per-family", type=int, default=12)
    ap.add_argument("--mass", type=float, nargs=2, default=(LOW, HIGH), metavar=("LOW", "HIGH"))
    ap.add_argument("--runway", choices=("own", "drawn"), default="own")
    ap.add_argument("--seed-base", type=int, default=SEED_BASE)
    args = ap.parse_args()
    band = {"low": args.mass[0], "high": args.mass[1], "runway": args.runway, "seed_base": args.seed_base}
    for m in args.models:
        rate, bad = fly(m, args.per_family, **band)
        print(f"{m}: usable {rate:.3f} of {8 * 3 * args.per_family}; failed: {', '.join(bad) or '-'}", flush=True)


if __name__ == "__main__":
    main()
