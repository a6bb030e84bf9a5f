"""The :class:`Policy` every tool flies, and the names of the built-in controllers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from ..envs import DEFAULT_ENV, make_env

BUILTIN_POLICIES = ("pid", "pid-adaptive", "zero", "full", "random")


@dataclass
class Policy:
    """A controller for the tools: ``policy(obs) -> action`` plus what it needs to run correctly.

    Attributes:
        name: the spec it was loaded from (``pid``, ``random``, a model path, ...).
        action_mode: the env action mode it acts in (``direct``, ``slip``, ``residual``).
        act: the action function.
        reset: called at the start of every landing (the PID clears its state).
        model: the SB3 model, for batched predictions (None for the built-in policies).
        normalize: the observation normalization the model was trained with (identity if none).
        normalization_file: where that normalization came from (None if none).
        env: the env version it acts in (``"v0"``, ``"v1"``; a model's from its metadata).
        env_kwargs: the env arguments it was trained with that shape its observation (``history``,
            ``health_obs``).
        act_batch: ``act_batch(obs, episode_start)`` for K envs at once (SB3 models; None otherwise).
    """

    name: str
    action_mode: str
    act: Callable[[np.ndarray], np.ndarray]
    reset: Callable[[], None] = lambda: None
    model: Any = None
    normalize: Callable[[np.ndarray], np.ndarray] = np.asarray
    normalization_file: Path | None = None
    env: str = DEFAULT_ENV
    env_kwargs: dict = None  # type: ignore[assignment]
    act_batch: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.env_kwargs is None:
            self.env_kwargs = {}

    def make_env(self, **kwargs) -> gym.Env:
        """The env this policy acts in: its version, action mode and observation settings."""
        return make_env(self.action_mode, self.env, **{**self.env_kwargs, **kwargs})

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)
