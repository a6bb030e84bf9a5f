"""``brake render``: one landing under a controller rendered to a PNG (the env's rgb_array).

The controller is the reference PID by default, or any ``--policy`` that ``brake eval`` accepts
(an SB3 model runs in the action mode of its metadata).
"""

from __future__ import annotations

import argparse

import matplotlib.image

from brake_env import cli
from brake_env.files import atomic_open

from ..common import load_policy, make_env


def build_parser(prog: str = "brake render") -> argparse.ArgumentParser:
    """The command line of ``brake render``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--scenario", type=cli.scenario_name, default="heavy/wet_asphalt", help="scenario config/runway")
    ap.add_argument("--policy", default="pid", help="pid, pid-adaptive, zero, full, random or an SB3 model .zip")
    cli.add_seed(ap)
    ap.add_argument("--out", type=cli.output_file, default="landing.png", help="PNG file")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), lambda args: _main(args), argv)


def _main(args) -> int:
    try:
        pol = load_policy(args.policy, seed=args.seed)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    env = make_env(pol.action_mode, render_mode="rgb_array")
    obs, _ = env.reset(seed=args.seed, options={"scenario": args.scenario})
    pol.reset()
    while True:
        obs, _, te, tr, info = env.step(pol(obs))
        if te or tr:
            break
    with atomic_open(args.out, "wb") as f:
        matplotlib.image.imsave(f, env.render(), format="png")
    s = info["landing"]
    print(f"{args.out}: {args.scenario} under {args.policy}, {s['end_reason']}, {s['stopping_distance_m']:.1f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
