"""``brake dataset``: an offline-RL dataset (Minari) of a controller's landings, drawn as in training.

The landings fly in the batched vector env (the compiled kernels) on brakes and tires that wear
from landing to landing, their scenarios drawn from the training split (the 32 test scenarios kept
out unless ``--include-test``); the dataset goes to Minari's datasets folder (``MINARI_DATASETS_PATH``,
else ``~/.minari/datasets``) or ``--root``, and loads with ``minari.load_dataset(NAME)``
(docs/datasets.md).

The command line only; the work is :mod:`train.dataset`."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from brake_env import cli
from brake_env.splits import SPLITS

from ..envs import ENV_VERSIONS


def build_parser(prog: str = "brake dataset") -> argparse.ArgumentParser:
    """The command line of ``brake dataset``."""
    from ..dataset import DEFAULT_N_ENVS

    ap = cli.parser(prog, __doc__)
    ap.add_argument(
        "--policy",
        default="pid",
        help="pid, pid-adaptive, zero, full, random, an SB3 model .zip or its folder, a TorchScript/ONNX file "
        "(.pt, .ts, .onnx), or module:callable (what brake eval --policy takes)",
    )
    ap.add_argument("--landings", type=cli.positive_int, default=1000, help="landings (episodes) in the dataset")
    ap.add_argument(
        "--out",
        required=True,
        metavar="NAME",
        help="Minari dataset id, (namespace/)name-v<version>, e.g. brake/pid-v0",
    )
    ap.add_argument(
        "--root",
        type=Path,
        default=None,
        metavar="DIR",
        help="datasets folder (default: $MINARI_DATASETS_PATH, else ~/.minari/datasets)",
    )
    ap.add_argument(
        "--n-envs",
        type=cli.positive_int,
        default=DEFAULT_N_ENVS,
        help="brake campaigns flown side by side, sub-env i seeded seed + i (brake train's default)",
    )
    ap.add_argument(
        "--split",
        choices=sorted(SPLITS),
        default=None,
        help="training split the scenarios are drawn from (default: v1; paper32 for a v0 policy)",
    )
    ap.add_argument(
        "--include-test",
        action="store_true",
        help="also fly the 32 test scenarios (half of the landings; without it they are kept out)",
    )
    ap.add_argument("--env", choices=ENV_VERSIONS, default=None, help="env version (default: the model's; v1)")
    cli.add_seed(ap)
    ap.add_argument("--overwrite", action="store_true", help="replace an existing dataset of that name")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


def _main(args) -> int:
    cli.require_extra("dataset", "brake dataset")
    from ..dataset import write_dataset

    try:
        res = write_dataset(
            args.out,
            args.policy,
            args.landings,
            seed=args.seed,
            n_envs=args.n_envs,
            split=args.split,
            include_test=args.include_test,
            env=args.env,
            root=args.root,
            overwrite=args.overwrite,
            progress=not args.no_progress,
        )
    except (ValueError, OSError) as exc:
        raise cli.UsageError(str(exc)) from None
    root = "" if args.root is None else f"MINARI_DATASETS_PATH={os.fspath(args.root)} "
    print(
        f"{res['dataset_id']}: {res['episodes']} landings, {res['steps']} steps, {res['size_MB']:.1f} MB, "
        f"mean return {res['mean_return']:.4f} -> {res['path']}"
    )
    print(f"load it with: {root}python -c \"import minari; print(minari.load_dataset('{res['dataset_id']}'))\"")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
