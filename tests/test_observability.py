"""Watching and tracking: the live window (render_mode="human"), the vector envs' sub-env 0 frames,
MP4 videos of landings (brake eval/render --video), W&B tracking of brake train (offline) and the
CleanRL-style example (examples/cleanrl_ppo.py) judged by brake eval."""

from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import brake_env
from baselines import PIDPolicy
from brake_env.env import AircraftBrakeEnv
from brake_env.vector import AircraftBrakeVectorEnv

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def agg(monkeypatch):
    """A headless matplotlib (MPLBACKEND=Agg), as in CI."""
    import matplotlib.pyplot as plt

    monkeypatch.setenv("MPLBACKEND", "Agg")
    plt.switch_backend("Agg")
    yield plt
    plt.close("all")


def _fly(env, steps: int, seed: int = 0, scenario: str = "heavy/dry_asphalt") -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed, options={"scenario": scenario})
    pid, out = PIDPolicy(), [obs]
    for _ in range(steps):
        obs, *_ = env.step(pid(obs[-5:]))
        out.append(obs)
    return out


def test_human_mode_draws_a_live_window_headless_and_leaves_the_trajectory(agg):
    assert "human" in AircraftBrakeEnv.metadata["render_modes"]
    env = gym.make(brake_env.ENV_ID_V1, render_mode="human", render_every=5)
    obs = _fly(env, 12)
    u = env.unwrapped
    win = u._window
    assert win.frames == 3  # touchdown, steps 5 and 10: reset and step draw by themselves
    assert env.render() is None and win.frames == 3  # (no new drawing between render_every steps)
    assert np.array_equal(np.asarray(win.image.get_array()), u._frame) and u._frame.std() > 0
    number = win.fig.number
    assert agg.fignum_exists(number)
    np.testing.assert_array_equal(obs, _fly(gym.make(brake_env.ENV_ID_V1), 12))  # same physics, bit for bit
    env.close()
    assert not agg.fignum_exists(number)


def test_vector_envs_render_sub_env_0_as_the_single_env(agg):
    with pytest.raises(ValueError, match="render_mode"):
        AircraftBrakeVectorEnv(2, render_mode="human")
    ve = gym.make_vec(brake_env.ENV_ID_V1, num_envs=2, vectorization_mode="vector_entry_point", render_mode="rgb_array")
    assert ve.metadata["render_modes"] == ["rgb_array"] and ve.metadata["render_fps"] == 100
    single = gym.make(brake_env.ENV_ID_V1, render_mode="rgb_array")
    ve.reset(seed=0, options={"scenario": "heavy/dry_asphalt"})  # sub-env 0: seed 0
    single.reset(seed=0, options={"scenario": "heavy/dry_asphalt"})
    for _ in range(23):
        ve.step(np.full((2, 1), 0.2, np.float32))
        single.step(np.full(1, 0.2, np.float32))
    np.testing.assert_array_equal(ve.render(), single.render())
    assert gym.make_vec(brake_env.ENV_ID_V1, num_envs=2, vectorization_mode="vector_entry_point").render() is None

    from train.sb3_vec import BrakeSB3VecEnv

    sb3 = BrakeSB3VecEnv(2, seed=0, render_mode="rgb_array")
    sb3.reset()
    sb3.step(np.zeros((2, 1)))
    assert sb3.render().shape == single.render().shape and len(sb3.get_images()) == 1


def _mp4(path: Path) -> tuple[float, int]:
    """(fps, frame count) of an MP4, read back by imageio-ffmpeg."""
    import imageio_ffmpeg

    frames = imageio_ffmpeg.read_frames(str(path))
    meta = next(frames)
    return float(meta["fps"]), sum(1 for _ in frames)


def test_eval_video_lasts_the_landing_and_is_written_atomically(tmp_path, capsys):
    from train.cli.eval import main
    from train.policies import Policy
    from train.video import record_landings

    video, js = tmp_path / "landing.mp4", tmp_path / "eval.json"
    assert main(["--scenarios", "heavy/dry_asphalt", "--video", str(video), "--json", str(js), "--no-progress"]) == 0
    t = json.loads(js.read_text())["records"][0]["stopping_time_s"]
    fps, n = _mp4(video)
    assert fps == pytest.approx(100 / 5)  # control rate / render_every: real time
    assert abs(n / fps - t) <= 1 / fps and n == math.ceil(round(t / 0.05, 6))
    # a recording that fails midway leaves the earlier file as it was, and no temporary file
    before = video.read_bytes()
    calls = {"n": 0}

    def failing(obs):
        calls["n"] += 1
        if calls["n"] > 30:
            raise RuntimeError("controller fault")
        return np.zeros(1, np.float32)

    with pytest.raises(RuntimeError, match="controller fault"):
        record_landings(Policy("failing", "direct", failing), video, [("heavy/dry_asphalt", 0.0)])
    assert video.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["eval.json", "landing.mp4"]
    with pytest.raises(SystemExit):
        main(["--scenarios", "heavy/dry_asphalt", "--video", str(video), "--video-landings", "2"])
    assert "--video-landings 2: the evaluation flies 1 landing" in capsys.readouterr().err


def test_render_video(tmp_path):
    from train.cli.render import main

    video = tmp_path / "r.mp4"
    assert main(["--scenario", "light/dry_asphalt", "--video", str(video)]) == 0
    fps, n = _mp4(video)
    steps = len(_fly_pid(gym.make(brake_env.ENV_ID_V1), "light/dry_asphalt")) - 1
    assert fps == pytest.approx(20) and n == math.ceil(steps / 5) and not (tmp_path / "landing.png").exists()


def _fly_pid(env, scenario: str) -> list:
    obs, _ = env.reset(seed=0, options={"scenario": scenario})
    pid, out = PIDPolicy(), [obs]
    while True:
        obs, _, te, tr, _ = env.step(pid(obs))
        out.append(obs)
        if te or tr:
            return out


def _wandb_records(run_dir: Path):
    """The records of an offline run's ``.wandb`` file (W&B's LevelDB-style log of protobufs)."""
    from wandb.proto import wandb_internal_pb2 as pb

    (file,) = run_dir.glob("*.wandb")
    data, pos, buf = file.read_bytes(), 7, b""
    assert data[:4] == b":W&B"
    while pos + 7 <= len(data):
        if 32768 - pos % 32768 < 7:  # (block padding)
            pos += 32768 - pos % 32768
            continue
        _, n, kind = struct.unpack("<IHB", data[pos : pos + 7])
        chunk, pos = data[pos + 7 : pos + 7 + n], pos + 7 + n
        if kind == 0:
            break
        buf = chunk if kind in (1, 2) else buf + chunk
        if kind in (1, 4):
            rec = pb.Record()
            rec.ParseFromString(buf)
            yield rec


@pytest.mark.sb3
def test_brake_train_wandb_offline_run_holds_landing_metrics_config_and_summary(tmp_path):
    """In a child process: W&B's service, signal handlers and atexit hooks stay out of the test
    worker (an xdist worker that later starts a local Ray instance crashed once beside them)."""
    import subprocess

    from tests.subproc import child_env

    env = child_env(WANDB_MODE="offline", WANDB_DIR=str(tmp_path), WANDB_SILENT="true")
    out = tmp_path / "agent"
    argv = ["--action-mode", "direct", "--timesteps", "1024", "--n-envs", "4", "--scenarios", "light/dry_asphalt"]
    argv += ["--eval-every", "0", "--no-progress", "--out", str(out), "--wandb", "brake-test", "--wandb-tags", "ci,x"]
    check = "import sys, wandb; from train.cli.train import main; rc = main(sys.argv[1:]); "
    check += "assert not wandb.patched['tensorboard'], 'the TensorBoard patch undone'; sys.exit(rc)"
    r = subprocess.run([sys.executable, "-c", check, *argv], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    (run,) = (tmp_path / "wandb").glob("offline-run-*")
    history, config, summary, tags = set(), {}, {}, []
    for rec in _wandb_records(run):
        kind = rec.WhichOneof("record_type")
        if kind == "history":
            history |= {"/".join(i.nested_key) or i.key for i in rec.history.item}
        elif kind == "run":
            config.update({u.key: json.loads(u.value_json) for u in rec.run.config.update})
            tags = list(rec.run.tags)
        elif kind == "summary":
            summary.update({"/".join(u.nested_key) or u.key: json.loads(u.value_json) for u in rec.summary.update})
    for key in ("landing/stop_rate", "landing/lock_rate", "landing/brake_life_used_pct", "rollout/ep_rew_mean"):
        assert key in history, sorted(history)
    assert config["algo"] == "PPO" and config["seed"] == 0 and config["kit_version"] == brake_env.__version__
    assert config["algo_params"]["n_steps"] == 512 and config["tensorboard"] == str(out / "tensorboard")
    assert tags == ["ci", "x"]
    assert summary["final/agent/n_scenarios"] == 1 and summary["final/pid/n_stopped"] == 1
    settings = json.loads((out / "model.json").read_text())["settings"]
    assert settings["wandb_run"] == run.name.rsplit("-", 1)[1]  # (a --resume continues this run)


def test_wandb_flags_give_one_line_errors(tmp_path, monkeypatch, capsys):
    from train.cli.train import main

    monkeypatch.setitem(sys.modules, "wandb", None)  # (not installed)
    for argv, msg in ((["--wandb", "p"], "--wandb needs the wandb package"),
                      (["--wandb-entity", "me"], "--wandb-entity needs --wandb PROJECT")):  # fmt: skip
        with pytest.raises(SystemExit) as exc:
            main([*argv, "--out", str(tmp_path / "a"), "--timesteps", "64"])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err
    assert not (tmp_path / "a" / "model.zip").exists()


@pytest.mark.sb3
def test_cleanrl_example_trains_saves_and_is_judged_by_brake_eval(tmp_path, monkeypatch):
    import runpy

    from train.evaluation import evaluate

    mod = runpy.run_path(str(ROOT / "examples" / "cleanrl_ppo.py"))
    agent = tmp_path / "run" / "agent.pt"
    args = mod["parse_args"](["--total-timesteps", "1024", "--num-envs", "4", "--num-steps", "128",
                              "--update-epochs", "1", "--num-minibatches", "2", "--save-path", str(agent)])  # fmt: skip
    assert mod["train"](args) == agent and agent.is_file()
    assert list((tmp_path / "run" / "tb").glob("events.out.tfevents.*"))
    monkeypatch.setenv("BRAKE_CLEANRL_AGENT", str(agent))
    spec = f"{ROOT / 'examples' / 'cleanrl_ppo.py'}:policy"
    recs, summary = evaluate(spec, "light/dry_asphalt,heavy/ice")
    assert summary["n_scenarios"] == 2 and recs == evaluate(spec, "light/dry_asphalt,heavy/ice")[0]
    monkeypatch.setenv("BRAKE_CLEANRL_AGENT", str(tmp_path / "none.pt"))
    with pytest.raises(ValueError, match="no agent at"):
        evaluate(spec, "light/dry_asphalt")
