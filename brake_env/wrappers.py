"""Env wrappers of the task itself (not of a controller): ``RandomBrakeAge``.

``RandomBrakeAge`` trains a controller on brakes of every age. One training run flies a few
dozen landings per sub-env, a small part of a brake's ~300-landing life, so without it an agent
sees new brakes only (mu_b near its new-brake level) and is evaluated on mid-life and worn ones.
Every ``every`` landings it installs a brake at a life fraction w ~ U[low, high]
(:meth:`brake_env.BrakeState.at_wear_fraction`, the ``wear_fraction`` reset option); between
draws the brake wears on as usual, so a HUMS monitor outside it sees that brake's landings.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class BrakeAgeDraws:
    """The brake ages of :class:`RandomBrakeAge` for one wheel: a generator and a landing count.

    :meth:`options` turns one reset's ``(seed, options)`` into the options that reset installs
    (``wear_fraction`` every ``every`` landings) and the drawn age; the wrapper and the vector env
    (``AircraftBrakeVectorEnv(brake_age=...)``, one per sub-env) share it, so that both draw the
    same ages."""

    def __init__(self, low: float = 0.0, high: float = 0.9, every: int = 5):
        RandomBrakeAge.check_args(low, high, every)
        self.low, self.high, self.every = float(low), float(high), int(every)
        self._rng: np.random.Generator | None = None
        self._count = 0  # landings flown on the current drawn brake

    def options(self, seed: int | None, options: dict[str, Any] | None) -> tuple[dict[str, Any] | None, float | None]:
        """(the reset's options, the drawn wear fraction or None) for a reset with ``seed``."""
        if seed is not None or self._rng is None:
            self._rng = np.random.default_rng(None if seed is None else [int(seed), 0xB4A6E])
            self._count = 0
        opts = dict(options or {})
        age = None
        if opts.get("brake_state") is not None or opts.get("wear_fraction") is not None:
            self._count = 1
        else:
            if self._count % self.every == 0:
                age = float(self._rng.uniform(self.low, self.high))
                opts["wear_fraction"] = age
            self._count += 1
        return opts or None, age


class RandomBrakeAge(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Install a brake of random age every ``every`` landings.

    Args:
        env: an ``AircraftBrakeEnv`` (possibly wrapped).
        low, high: the range of the life fraction w drawn uniformly (0 <= low <= high < 1).
        every: landings per drawn brake (>= 1); the first landing after ``reset(seed=...)`` draws.

    The draws come from a generator seeded by ``reset(seed=s)`` (from OS entropy if the first
    reset is unseeded), so the same seed gives the same brake ages. A reset whose ``options``
    install a brake themselves (``brake_state``, ``wear_fraction``) keeps that brake and
    restarts the count. The reset info carries ``brake_age`` (the drawn w, or None for a
    landing on the brake already installed).
    """

    def __init__(self, env: gym.Env, low: float = 0.0, high: float = 0.9, every: int = 5):
        gym.utils.RecordConstructorArgs.__init__(self, low=low, high=high, every=every)
        gym.Wrapper.__init__(self, env)
        self.draws = BrakeAgeDraws(low, high, every)
        self.low, self.high, self.every = self.draws.low, self.draws.high, self.draws.every

    @staticmethod
    def check_args(low: float, high: float, every: int) -> None:
        """``ValueError`` unless 0 <= low <= high < 1 and ``every`` is an integer >= 1."""
        for name, v in (("low", low), ("high", high)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise ValueError(f"RandomBrakeAge: {name} must be a finite number, got {v!r}")
        if not (0.0 <= low <= high < 1.0):
            raise ValueError(f"RandomBrakeAge: need 0 <= low <= high < 1, got low={low}, high={high}")
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"RandomBrakeAge: every must be an integer >= 1, got {every!r}")

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        opts, age = self.draws.options(seed, options)
        obs, info = self.env.reset(seed=seed, options=opts)
        return obs, {**info, "brake_age": age}


__all__ = ["BrakeAgeDraws", "RandomBrakeAge"]
