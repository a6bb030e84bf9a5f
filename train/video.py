"""MP4 videos of landings: ``brake eval --video`` and ``brake render --video``.

A landing is filmed in the env's ``rgb_array`` mode, one frame per ``render_every`` control steps
(the state at the end of each block of steps, the last one at the landing's end), and encoded
at ``fps = control rate / render_every`` frames per second (20 fps for 0.01 s control and the
default ``render_every`` 5): the video lasts as long as the landing, to within one frame. The
encoder is imageio-ffmpeg (the ``[train]`` extra; its own ffmpeg binary), fed frame by frame, so a
long landing never sits in memory; the file is written atomically (:func:`brake_env.files.atomic_open`:
a failed or interrupted recording leaves an earlier file of that name intact).
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.files import atomic_open


def _ffmpeg():
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ValueError(
            "--video needs imageio-ffmpeg (pip install 'aircraft-brake-gym[train]', or pip install imageio-ffmpeg)"
        ) from None
    return imageio_ffmpeg


def check_video_path(path: str | os.PathLike) -> Path:
    """``path`` as a video target: an ``.mp4`` file name, and the encoder installed (``ValueError`` if not)."""
    p = Path(path)
    if p.suffix.lower() != ".mp4":
        raise ValueError(f"--video: {p} must be an .mp4 file")
    _ffmpeg()
    return p


@contextmanager
def video_writer(path: str | os.PathLike, fps: float) -> Iterator[Callable[[np.ndarray], None]]:
    """A function ``add(frame)`` taking (H, W, 3) uint8 frames; the MP4 (H.264, yuv420p) appears at
    ``path`` when the block ends normally (atomically), with every frame added; odd sizes are
    padded to even ones (the codec's need)."""
    ffmpeg = _ffmpeg()
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    target = check_video_path(path)
    with tempfile.TemporaryDirectory(prefix="brake-video-") as tmp:
        tmp_file = Path(tmp) / "video.mp4"
        gen = None
        size = None
        count = 0

        def add(frame: np.ndarray) -> None:
            nonlocal gen, size, count
            f = np.asarray(frame, dtype=np.uint8)
            if f.ndim != 3 or f.shape[2] != 3:
                raise ValueError(f"video frames must be (H, W, 3) uint8 images, got shape {f.shape}")
            h, w = f.shape[:2]
            if h % 2 or w % 2:
                f = np.pad(f, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")
            if gen is None:
                size = (f.shape[1], f.shape[0])
                gen = ffmpeg.write_frames(
                    str(tmp_file), size, fps=fps, codec="libx264", macro_block_size=2, ffmpeg_log_level="error"
                )
                gen.send(None)
            elif (f.shape[1], f.shape[0]) != size:
                raise ValueError(f"video frames must all have one size: {size}, then {(f.shape[1], f.shape[0])}")
            gen.send(np.ascontiguousarray(f))
            count += 1

        try:
            yield add
        finally:
            if gen is not None:
                gen.close()  # (ffmpeg finishes the file)
        if count == 0:
            raise ValueError(f"no frames to write into {target}")
        with tmp_file.open("rb") as src, atomic_open(target, "wb") as dst:
            shutil.copyfileobj(src, dst)


def fly_filmed(env, policy, add: Callable[[np.ndarray], None], **reset_kwargs: Any) -> tuple[dict, int]:
    """One landing of ``policy`` (a :class:`train.policies.Policy`) in ``env`` (``render_mode="rgb_array"``),
    each drawing passed to ``add``; returns (the landing summary, the number of frames)."""
    from .flights import Flight, fly_one

    every = env.unwrapped.render_every
    count = {"steps": 0, "frames": 0}

    def film(e, ended: bool) -> None:
        count["steps"] += 1
        if ended or count["steps"] % every == 0:
            add(e.render())
            count["frames"] += 1

    flight = Flight(reset_kwargs.get("seed"), dict(reset_kwargs.get("options") or {}))
    return fly_one(env, policy, flight, film), count["frames"]


def video_fps(env) -> float:
    """Frames per second at which frames ``render_every`` control steps apart play in real time."""
    u = env.unwrapped
    return 1.0 / (u.sim.control_period * u.render_every)


def record_landings(
    policy,
    path: str | os.PathLike,
    landings: list[tuple[str, float]],
    seed: int = 0,
    profile: str = "nominal",
) -> list[dict[str, Any]]:
    """An MP4 at ``path`` of ``policy``'s landings ``(scenario, wear fraction)``, one after the other,
    each reset with ``seed`` as ``brake eval`` resets it; returns each landing's summary with its
    ``frames`` and ``video_s`` (the frames' duration)."""
    from .policies import load_policy

    pol = load_policy(policy, seed=seed) if isinstance(policy, str) else policy
    env = pol.make_env(render_mode="rgb_array")
    out = []
    try:
        fps = video_fps(env)
        with video_writer(path, fps) as add:
            for sc, w in landings:
                options = {"scenario": sc, "profile": profile, **({"wear_fraction": w} if w > 0 else {})}
                summary, n = fly_filmed(env, pol, add, seed=seed, options=options)
                out.append({**summary, "frames": n, "video_s": n / fps})
    finally:
        env.close()
    return out
