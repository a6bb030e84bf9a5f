"""``brake render``: one landing under a controller rendered to a PNG (the env's rgb_array), or
filmed into an MP4 (``--video``, real-time duration, :mod:`train.video`).

The controller is the reference PID by default, or any ``--policy`` that ``brake eval`` accepts
(an SB3 model runs in the action mode of its metadata).
"""

from __future__ import annotations

import argparse

import matplotlib.image

from brake_env import cli
from brake_env.files import atomic_open

from ..flights import Flight, fly_one
from ..policies import load_policy


def build_parser(prog: str = "brake render") -> argparse.ArgumentParser:
    """The command line of ``brake render``."""
    ap = cli.parser(prog, __doc__)
    ap.add_argument("--scenario", type=cli.scenario_name, default="heavy/wet_asphalt", help="scenario config/runway")
    ap.add_argument(
        "--policy",
        default="pid",
        help="pid, pid-adaptive, zero, full, random, an SB3 model .zip or its folder, a TorchScript/ONNX file "
        "(.pt, .ts, .onnx), or module:callable (what brake eval --policy takes)",
    )
    cli.add_seed(ap)
    ap.add_argument(
        "--out", type=cli.output_file, default=None, help="PNG file (default landing.png, none with --video alone)"
    )
    ap.add_argument("--video", type=cli.output_file, default=None, help="MP4 file of the landing (the [train] extra)")
    return ap


def main(argv: list[str] | None = None) -> int:
    return cli.run(build_parser(), lambda args: _main(args), argv)


def _main(args) -> int:
    if args.out is None and args.video is None:
        args.out = cli.output_file("landing.png")
    try:
        pol = load_policy(args.policy, seed=args.seed)
        if args.video is not None:
            from ..video import check_video_path, fly_filmed, video_fps, video_writer

            check_video_path(args.video)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    env = pol.make_env(render_mode="rgb_array")  # (its version and observation settings)
    flight = Flight(args.seed, {"scenario": args.scenario})
    try:  # (a policy's bad action or failing reset(): one line, as brake eval; no video file is written)
        if args.video is not None:
            with video_writer(args.video, video_fps(env)) as add:
                s, frames = fly_filmed(env, pol, add, seed=flight.seed, options=flight.options)
        else:
            s = fly_one(env, pol, flight)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    if args.video is not None:
        print(f"{args.video}: {frames} frames, {frames * 1.0 / video_fps(env):.2f} s of video")
    if args.out is not None:
        with atomic_open(args.out, "wb") as f:
            matplotlib.image.imsave(f, env.render(), format="png")
    where = args.out if args.out is not None else args.video
    print(f"{where}: {args.scenario} under {args.policy}, {s['end_reason']}, {s['stopping_distance_m']:.1f} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
