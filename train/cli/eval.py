"""``brake eval``: evaluate a policy on the test scenarios (the paper's 32), each landing on a
brake installed at a given point of its life (``--wear``, default a new brake).

The command line only; the work is :mod:`train.evaluation`."""

from __future__ import annotations

import argparse
from pathlib import Path

from brake_env import cli
from brake_env.splits import SPLITS

from ..envs import ACTION_MODES, ENV_VERSIONS
from ..evaluation import COLUMNS, evaluate, parse_wear, summary_line
from ..outputs import markdown_table, write_outputs


def build_parser(prog: str = "brake eval") -> argparse.ArgumentParser:
    """The command line of ``brake eval``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument(
        "--policy",
        default="pid",
        help="pid, pid-adaptive, zero, full, random, an SB3 model .zip or its folder (RL Zoo, huggingface_sb3), "
        "a TorchScript/ONNX file (.pt, .ts, .onnx), or module:callable / file.py:callable (docs/training.md)",
    )
    ap.add_argument(
        "--algo",
        default=None,
        help="SB3 algorithm of the .zip, any case, '_' or '-' (sbx-sac: SBX's; default: from its model.json)",
    )
    ap.add_argument(
        "--action-mode", choices=ACTION_MODES, default=None, help="action mode (default: from model.json; else direct)"
    )
    ap.add_argument(
        "--vecnormalize",
        type=Path,
        default=None,
        help="VecNormalize statistics of the model (default: found beside it)",
    )
    ap.add_argument(
        "--scenarios",
        type=cli.scenario_list,
        default="all",
        help="all, or comma-separated scenario/config/runway names",
    )
    ap.add_argument("--profile", default="nominal", choices=["nominal", "faulty"], help="brake degradation profile")
    ap.add_argument(
        "--env", choices=ENV_VERSIONS, default=None, help="env version (default: the model's; v1 for pid/zero/...)"
    )
    ap.add_argument(
        "--wear",
        type=_wear_arg,
        default=(0.0,),
        help="brake life fractions to evaluate at, comma-separated (default 0: a new brake; e.g. 0,0.5,0.9)",
    )
    ap.add_argument(
        "--split", choices=sorted(SPLITS), default=None, help="flag the scenarios this training split held out"
    )
    cli.add_seed(ap)
    ap.add_argument("--json", type=cli.output_file, default=None, help="write records and summary as JSON")
    ap.add_argument("--csv", type=cli.output_file, default=None, help="write the records as CSV")
    ap.add_argument(
        "--video",
        type=cli.output_file,
        default=None,
        help="also film the first landing(s) into this MP4 (real-time duration; needs the [train] extra)",
    )
    ap.add_argument(
        "--video-landings", type=cli.positive_int, default=1, help="landings in the --video, in evaluation order"
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), _main, argv)


def _main(args) -> int:
    if args.video is None and "video_landings" in args._given:
        raise cli.UsageError("--video-landings needs --video FILE.mp4")
    video = _video_landings(args) if args.video is not None else None
    try:
        records, summary = evaluate(
            args.policy,
            args.scenarios,
            args.seed,
            args.algo,
            args.action_mode,
            args.profile,
            progress=not args.no_progress,
            vecnormalize=args.vecnormalize,
            env=args.env,
            wear=args.wear,
            split=args.split,
        )
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    rows = [{**r, "brake_energy_J": f"{r['brake_energy_J'] / 1e6:.2f}"} for r in records]
    cols = COLUMNS if len(args.wear) == 1 else [COLUMNS[0], ("wear_fraction", "brake wear", "g"), *COLUMNS[1:]]
    print(markdown_table(rows, cols))
    print()
    if len(args.wear) == 1:
        print(summary_line(summary))
    else:
        for w, sm in summary["by_wear"].items():
            print(f"brake wear {float(w):g}: {summary_line(sm)}")
    write_outputs(
        records,
        summary,
        args.json,
        args.csv,
        {
            "policy": args.policy,
            "seed": args.seed,
            "action_mode": args.action_mode,
            "profile": args.profile,
            "env": args.env,
            "wear": list(args.wear),
            "split": args.split,
        },
    )
    if video is not None:
        _film(args, video)
    return 0


def _video_landings(args) -> list[tuple[str, float]]:
    """The ``--video`` landings (scenario, wear), checked before the evaluation runs."""
    from brake_env.params import select_scenarios

    from ..video import check_video_path

    try:
        check_video_path(args.video)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    pairs = [(sc.name, w) for w in args.wear for sc in select_scenarios(args.scenarios)]
    if args.video_landings > len(pairs):
        raise cli.UsageError(f"--video-landings {args.video_landings}: the evaluation flies {len(pairs)} landing(s)")
    return pairs[: args.video_landings]


def _film(args, landings: list[tuple[str, float]]) -> None:
    from ..policies import load_policy
    from ..video import record_landings

    try:
        pol = load_policy(args.policy, args.algo, args.seed, args.action_mode, args.vecnormalize, args.env)
        shots = record_landings(pol, args.video, landings, args.seed, args.profile)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    print(f"{args.video}: {len(shots)} landing(s), {sum(s['video_s'] for s in shots):.2f} s of video")


def _wear_arg(text: str) -> tuple[float, ...]:
    import argparse

    try:
        return parse_wear(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


if __name__ == "__main__":
    raise SystemExit(main())
