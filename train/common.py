"""Shared helpers of the command-line tools: env factories, policies, table output."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from brake_env import ENV_ID

ACTION_MODES = ("direct", "slip", "residual")


def make_env(action_mode: str = "direct", **env_kwargs) -> gym.Env:
    """The registered env, optionally under a PID action-mode wrapper."""
    from baselines import ResidualPIDWrapper, SlipReferenceWrapper

    if action_mode not in ACTION_MODES:
        raise ValueError(f"unknown action mode {action_mode!r}; expected one of {ACTION_MODES}")
    env = gym.make(ENV_ID, **env_kwargs)
    if action_mode == "slip":
        env = SlipReferenceWrapper(env)
    elif action_mode == "residual":
        env = ResidualPIDWrapper(env)
    return env


def load_policy(
    spec: str, algo: str | None = None, seed: int = 0
) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[], None]]:
    """(policy, reset) for ``pid``, ``zero`` (brake released), ``full``, ``random`` or an SB3 ``.zip``."""
    from baselines import PIDPolicy

    if spec == "pid":
        p = PIDPolicy()
        return p, p.reset
    if spec == "zero":
        return (lambda o: np.full(1, -1.0, np.float32)), (lambda: None)
    if spec == "full":
        return (lambda o: np.ones(1, np.float32)), (lambda: None)
    if spec == "random":
        rng = np.random.default_rng(seed)
        return (lambda o: rng.uniform(-1, 1, 1).astype(np.float32)), (lambda: None)
    path = Path(spec)
    if path.suffix == ".zip" and path.exists():
        import stable_baselines3 as sb3

        algo = (algo or _algo_from_meta(path)).upper()
        if not hasattr(sb3, algo):
            raise ValueError(f"unknown SB3 algorithm {algo!r}")
        model = getattr(sb3, algo).load(path, device="cpu")
        norm = _obs_normalizer(path.with_name("vecnormalize.pkl"))

        def act(o):
            return model.predict(norm(o), deterministic=True)[0]

        act.model = model  # lets brake-eval batch the predictions over scenarios
        act.normalize = norm
        return act, (lambda: None)
    raise ValueError(f"unknown policy {spec!r}: use pid, zero, full, random or a path to an SB3 .zip")


def _obs_normalizer(path: Path) -> Callable[[np.ndarray], np.ndarray]:
    """The observation normalization a ``VecNormalize`` saved at training (identity if none)."""
    if not path.exists():
        return lambda o: o
    import pickle

    with path.open("rb") as f:
        vn = pickle.load(f)
    rms, clip, eps = vn.obs_rms, vn.clip_obs, vn.epsilon

    def norm(o):
        return np.clip((o - rms.mean) / np.sqrt(rms.var + eps), -clip, clip).astype(np.float32)

    return norm


def _algo_from_meta(path: Path) -> str:
    meta = path.with_suffix(".json")
    if meta.exists():
        return json.loads(meta.read_text()).get("algo", "PPO")
    return "PPO"


def write_outputs(
    records: Sequence[dict[str, Any]],
    summary: dict[str, Any],
    json_path: Path | None,
    csv_path: Path | None,
    extra: dict | None = None,
) -> None:
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(
            json.dumps({**(extra or {}), "records": list(records), "summary": summary}, indent=2) + "\n"
        )
    if csv_path and records:
        csv_path.parent.mkdir(parents=True, exist_ok=True)
        with csv_path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(records[0]))
            w.writeheader()
            w.writerows(records)


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str, str]]) -> str:
    """Markdown table; columns are (key, header, format)."""
    head = "| " + " | ".join(h for _, h, _ in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_fmt(r.get(k), f) for k, _, f in columns) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def _fmt(v: Any, f: str) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, f) if f else str(v)
