"""Policies written as plain Python for ``brake eval --policy examples.callable_policy:PID`` and
``train.evaluation.evaluate`` (the contract: :mod:`train.policies.external`)."""

from __future__ import annotations

import numpy as np

from baselines import PIDPolicy


class PID:
    """The kit's PID slip controller as a ``module:callable`` policy: a class, so the tools
    instantiate it; ``reset()`` takes no mask, so it runs one landing at a time."""

    action_mode = "direct"

    def __init__(self) -> None:
        self.pid = PIDPolicy()

    def reset(self) -> None:
        self.pid.reset()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.stack([self.pid(o) for o in obs])


def half_brake(obs: np.ndarray) -> np.ndarray:
    """A stateless policy (a function of the observation batch): half the servo current, every lane."""
    return np.zeros((len(obs), 1), np.float32)
