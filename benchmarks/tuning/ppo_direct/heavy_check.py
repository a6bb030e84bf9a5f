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
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

SEED_BASE = 400_000
LOW, HIGH = 4300.0, 4450.0


def heavy_landings(per_family: int = 12) -> tuple[list, list[int]]:
    """(scenarios, reset seeds) of the check."""
    from brake_env.params import CONFIGS, RUNWAYS, SCENARIO_NAMES, AircraftConfig
    from brake_env.splits import FRICTION_ORDER, get_split

    dist = get_split("v1").train_distribution()
    heavy = max(CONFIGS, key=lambda c: c.mass)
    scen, seeds = [], []
    for k, fam in enumerate(FRICTION_ORDER):
        own = next(r for r in RUNWAYS if r.name == fam)
        for j in range(per_family):
            seed = SEED_BASE + 100 * k + j
            rng = np.random.default_rng(seed)
            sc = dist.draw(rng, family=fam)
            m = LOW + (HIGH - LOW) * float(rng.random())
            v = float(np.interp(m, [c.mass for c in CONFIGS], [c.touchdown_speed for c in CONFIGS]))
            config = AircraftConfig(f"m{m:.0f}", m, v, heavy.payload_class)
            scen.append(dataclasses.replace(sc, config=config, runway=own))
            seeds.append(seed)
    assert not {s.name for s in scen} & set(SCENARIO_NAMES)
    return scen, seeds


def fly(model: str, per_family: int = 12) -> tuple[float, list[str]]:
    """(usable rate, failed scenarios) of ``model`` on the check's landings."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from train.common import load_policy
    from train.validation import VALIDATION_WEAR, _fly_reset, score, validation_vec_env

    pol = load_policy(model)
    scen, seeds = heavy_landings(per_family)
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
    args = ap.parse_args()
    for m in args.models:
        rate, bad = fly(m, args.per_family)
        print(f"{m}: usable {rate:.3f} of {8 * 3 * args.per_family}; failed: {', '.join(bad) or '-'}", flush=True)


if __name__ == "__main__":
    main()
