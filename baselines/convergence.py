"""Integrator convergence table: PID stopping distance at the default step vs a 10x finer step.

``brake fit convergence`` prints, for each scenario, the stopping
distance with 10 physics sub-steps per 10 ms control period (dt = 1 ms, the
default) and with 100 and 125 (dt = 0.1 and 0.08 ms, the converged
reference), same seed, same sensor noise.
"""

from __future__ import annotations

import numpy as np

from brake_env import cli
from brake_env.landing import BrakeCampaign
from brake_env.params import SimulationParams, select_scenarios


def stopping_distance(name: str, substeps: int, seed: int = 0) -> float:
    from baselines.fastpath import simulate_landing
    from brake_env.params import get_scenario

    camp = BrakeCampaign(sim=SimulationParams(substeps=substeps))
    return simulate_landing(camp, np.random.default_rng(seed), get_scenario(name), record=False).summary[
        "stopping_distance_m"
    ]


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake fit convergence", __doc__)
    ap.add_argument(
        "--scenarios",
        type=cli.scenario_list,
        default="light/dry_asphalt,light/snow,light/ice,heavy/dry_asphalt,heavy/snow,heavy/ice",
        help="scenarios to integrate",
    )
    cli.add_seed(ap)
    return cli.run(ap, _run, argv)


def _run(args) -> int:
    print("| scenario | dt = 1 ms [m] | dt = 0.1 ms [m] | dt = 0.08 ms [m] | default vs reference |")
    print("|---|---|---|---|---|")
    for sc in select_scenarios(args.scenarios):
        d10, d100, d125 = (stopping_distance(sc.name, n, args.seed) for n in (10, 100, 125))
        print(f"| {sc.name} | {d10:.2f} | {d100:.2f} | {d125:.2f} | {100 * (d10 / d100 - 1):+.3f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
