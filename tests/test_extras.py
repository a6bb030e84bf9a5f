"""The [train] extra: SB3's progress bar and TensorBoard logs, and RecordVideo of a landing in real time."""

from __future__ import annotations

import json

import gymnasium as gym
import pytest

import brake_env
from baselines import PIDPolicy

pytestmark = pytest.mark.sb3


def test_sb3_progress_bar_and_tensorboard_log(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    venv = make_vec_env(brake_env.ENV_ID, n_envs=2, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, seed=0, device="cpu", tensorboard_log=str(tmp_path))
    model.learn(128, progress_bar=True)
    events = list(tmp_path.rglob("events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0


def test_brake_train_tensorboard_option(tmp_path):
    from train.cli.train import main

    out, tb = tmp_path / "agent", tmp_path / "tb"
    argv = ["--timesteps", "256", "--n-envs", "2", "--scenarios", "light/dry_asphalt", "--no-progress"]
    assert main([*argv, "--out", str(out), "--tensorboard", str(tb)]) == 0
    assert list(tb.rglob("events.out.tfevents.*"))
    assert json.loads((out / "model.json").read_text())["settings"]["tensorboard"] == str(tb)


def test_record_video_of_a_landing_is_fast_and_real_time(tmp_path):
    import time

    from moviepy import VideoFileClip

    t0 = time.perf_counter()
    env = gym.wrappers.RecordVideo(
        gym.make(brake_env.ENV_ID, render_mode="rgb_array"), str(tmp_path / "video"), disable_logger=True
    )
    obs, _ = env.reset(seed=0, options={"scenario": "heavy/dry_asphalt"})
    pid = PIDPolicy()
    while True:
        obs, _, te, tr, info = env.step(pid(obs))
        if te or tr:
            break
    env.close()
    wall = time.perf_counter() - t0
    assert wall < 10.0  # measured 3.5 s for the 7.6 s landing
    (video,) = (tmp_path / "video").glob("*.mp4")
    clip = VideoFileClip(str(video))
    assert clip.fps == 100 and clip.duration == pytest.approx(info["landing"]["stopping_time_s"], abs=0.02)
    clip.close()
