"""``brake report rewards``: the reward's terms per landing, by runway family, for a policy.

Flies ``--policy`` (default the PID) once on each of the 32 test scenarios of ``--env``
(default v1) with ``brake eval``'s procedure and prints the mean of every reward term per
runway family (each landing's terms sum to its return): the table of docs/environment.md.
"""

from __future__ import annotations

import numpy as np

from brake_env import cli
from brake_env.splits import FRICTION_ORDER

from ..envs import ENV_VERSIONS
from ..evaluation import evaluate
from ..outputs import markdown_table

TERMS = ("progress", "time", "brake_wear", "tire_wear", "lock", "overrun")


def reward_rows(policy: str = "pid", env: str = "v1", seed: int = 0) -> list[dict]:
    """One row per runway family (and one for all 32): mean of each term and of the return."""
    records, _ = evaluate(policy, "all", seed, env=env)
    rows = []
    for fam in (*FRICTION_ORDER, "all"):
        rs = [r for r in records if fam in ("all", r["family"])]
        row = {"family": fam, "landings": len(rs)}
        for t in TERMS:
            row[t] = float(np.mean([r[f"reward_{t}"] for r in rs]))
        row["return"] = float(np.mean([r["return"] for r in rs]))
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake report rewards", __doc__)
    ap.add_argument("--policy", default="pid", help="pid, pid-adaptive, zero, full, random, or an SB3 model .zip")
    ap.add_argument("--env", choices=ENV_VERSIONS, default="v1", help="env version (default v1)")
    cli.add_seed(ap)
    return cli.run(ap, _main, argv)


def _main(args) -> int:
    try:
        rows = reward_rows(args.policy, args.env, args.seed)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    cols = [("family", "runway family", ""), ("landings", "landings", "d")]
    cols += [(t, t.replace("_", " "), ".3f") for t in (*TERMS, "return")]
    print(markdown_table(rows, cols))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
