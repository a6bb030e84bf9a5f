"""The study's ice check: a direct-current model on ice landings of the training distribution.

The validation set holds 4 ice landings (12 with the three wears), drawn at random positions
between the ice and snow Burckhardt sets; the hardest runway of the family, the ice set itself
(the training distribution's edge, u = 0), is rarely among them. This check flies, for each
model, ``--landings`` ice landings drawn from the v1 training distribution at reset seeds
300000 + j (never a validation or test seed), each at the validation's three wears, twice: as
drawn ("draws") and with the runway set to the ice set itself, keeping the drawn aircraft
("edge"). Never a test scenario: the masses and touchdown speeds are the draws'.

    python benchmarks/tuning/ppo_direct/ice_check.py results/tuning/ppo_e13-s3/best/model.zip [...]

prints one line per model: the locked and stopped landings of each set.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

SEED_BASE = 300_000


def ice_landings(n: int, edge: bool) -> list:
    """The ``n`` ice scenarios of the check (the ice set itself under each aircraft if ``edge``).
    (The first edge check of ``brake benchmark``'s trainings flew these; it now flies every
    family's own set: :func:`train.validation.edge_scenarios`.)"""
    import dataclasses

    from brake_env.params import RUNWAYS
    from brake_env.splits import get_split

    dist = get_split("v1").train_distribution()
    drawn = [dist.draw(np.random.default_rng(SEED_BASE + j), family="ice") for j in range(n)]
    if not edge:
        return drawn
    ice = next(r for r in RUNWAYS if r.name == "ice")
    return [dataclasses.replace(sc, runway=ice) for sc in drawn]


def fly(model: str, n: int, edge: bool) -> tuple[int, int, int]:
    """(locked, stopped, landings) of ``model`` on the check's landings."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from train.policies import load_policy
    from train.policies.sb3 import read_model_meta
    from train.validation import VALIDATION_WEAR, validation_vec_env

    pol = load_policy(model)
    settings = read_model_meta(Path(model))["settings"]
    scen = ice_landings(n, edge)
    venv = validation_vec_env({**settings, "normalize": False}, landings=n)  # the policy normalizes itself
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    base._seeds = [SEED_BASE + j for _ in VALIDATION_WEAR for j in range(n)]
    base.set_options([{"wear_fraction": w, "scenario": scen[j]} for w in VALIDATION_WEAR for j in range(n)])
    obs = venv.reset()
    k = venv.num_envs
    done, start, lands = np.zeros(k, bool), np.ones(k, bool), [None] * k
    while not done.all():
        obs, _, d, infos = venv.step(np.asarray(pol.act_batch(obs, start)))
        start = d
        for i in np.flatnonzero(d & ~done):
            lands[i] = infos[i]["landing"]
        done |= d
    return sum(bool(x["locked"]) for x in lands), sum(bool(x["stopped"]) for x in lands), k


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+", help="direct-mode SB3 models (model.zip with its model.json)")
    ap.add_argument("--landings", type=int, default=16, help="ice landings per wear (default 16: 48 per set)")
    args = ap.parse_args()
    for m in args.models:
        out = []
        for name, edge in (("draws", False), ("edge", True)):
            lk, st, k = fly(m, args.landings, edge)
            out.append(f"{name}: {lk} locked, {st} stopped of {k}")
        print(f"{m}: " + "; ".join(out), flush=True)


if __name__ == "__main__":
    main()
