"""PPO-Lagrangian over Stable-Baselines3: constrained training on the env's safety cost.

The constrained problem (Altman's CMDP, in the Safety-Gymnasium convention) is

    maximize  E[return]   subject to   E[landing cost] <= cost_limit,

with the cost of :mod:`brake_env.cost` (``info["cost"]`` of every step: 1 per wheel lock, 1 per
runway overrun, 1 per second above slip 0.3). The PPO-Lagrangian of Ray et al. 2019 (Safety Gym)
and OmniSafe solves its Lagrangian relaxation ``max_pi min_{lambda >= 0} J_r - lambda (J_c - d)``
by alternating a policy step on the penalized objective and a dual step on lambda. As a small
layer over SB3 (any on-policy algorithm: PPO, A2C, RecurrentPPO, SBX-PPO):

* :class:`LagrangianReward`, a ``VecEnvWrapper``, replaces every step's reward by
  ``(r - lambda c) / (1 + lambda)`` (the ``1 + lambda`` keeps the penalized reward's scale as lambda
  grows) and sums each sub-env's costs into its landing's episode cost;
* :class:`LagrangianCallback`, after each rollout, takes the episode costs of the landings that
  finished in it and updates lambda by projected dual (sub)gradient ascent,

      lambda <- max(0, lambda + lr (mean episode cost - cost_limit)),

  (plain dual ascent, not the PID-Lagrangian of Stooke et al. 2020; a rollout in which no landing
  finished leaves lambda as it is) and logs ``train/lambda`` and ``train/episode_cost`` to the SB3
  logger. The new lambda penalizes the next rollout's rewards: the wrapper shapes the rewards as they
  are collected, so each rollout is trained with the lambda of the rollout before (Safety Gym's
  implementation applies the updated penalty to the batch just collected; with rollouts of a few
  thousand steps the difference is one dual step).

Put the wrapper inside ``VecNormalize`` (``VecNormalize(LagrangianReward(VecMonitor(env)))``):
normalization then sees the penalized reward the agent optimizes, and ``VecMonitor`` (inside)
records the env's own return. Lambda is the wrapper's attribute, so it travels with the training
env: ``brake train`` checkpoints it (``env.pkl``) and ``--resume`` goes on from it. Evaluation never
sees the wrapper: it judges the env's own reward and records (which carry each landing's ``cost``).

>>> from stable_baselines3 import PPO
>>> from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
>>> from train.sb3_vec import BrakeSB3VecEnv
>>> from train.lagrangian import LagrangianCallback, LagrangianReward
>>> venv = VecNormalize(LagrangianReward(VecMonitor(BrakeSB3VecEnv(8, seed=0, version=1))))
>>> # PPO("MlpPolicy", venv).learn(100_000, callback=LagrangianCallback(venv, cost_limit=0.5))
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

LAGRANGIAN_ALGOS = ("PPO", "A2C", "RECURRENTPPO", "SBX-PPO")
"""The algorithms a Lagrangian training takes: on-policy ones (an off-policy replay buffer would keep
rewards penalized with stale multipliers)."""

DEFAULT_LR = 0.05
"""Default dual learning rate: lambda moves by 0.05 per unit of cost above the limit, per rollout."""


def check_lagrangian(cost_limit: float, lr: float = DEFAULT_LR, init: float = 0.0) -> None:
    """``ValueError`` naming the argument unless ``cost_limit`` >= 0, ``lr`` > 0 and ``init`` >= 0
    (finite numbers)."""
    for name, v, low_ok in (("cost_limit", cost_limit, True), ("lagrangian_lr", lr, False),
                            ("lagrangian_init", init, True)):  # fmt: skip
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v!r}")
        if v < 0 or (v == 0 and not low_ok):
            raise ValueError(f"{name} must be {'>= 0' if low_ok else '> 0'}, got {v!r}")


class LagrangianReward(VecEnvWrapper):
    """Rewards ``(r - lambda c) / (1 + lambda)`` from ``infos[i]["cost"]``; the episode costs of the
    landings that finished (see the module docstring).

    Args:
        venv: an SB3 ``VecEnv`` whose step infos carry ``"cost"`` (the kit's envs and adapter do).
        lam: the initial multiplier lambda >= 0.

    Attributes:
        lam: the current multiplier (the callback updates it).
        episode_costs: the costs of the landings finished since :meth:`take_episode_costs`.
    """

    def __init__(self, venv: VecEnv, lam: float = 0.0):
        super().__init__(venv)
        check_lagrangian(0.0, DEFAULT_LR, lam)
        self.lam = float(lam)
        self._running = np.zeros(self.num_envs)
        self.episode_costs: list[float] = []

    def reset(self):
        self._running[:] = 0.0  # (a landing cut short is not a finished one)
        return self.venv.reset()

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        try:
            cost = np.array([info["cost"] for info in infos], dtype=np.float64)
        except KeyError:
            raise ValueError("LagrangianReward: the env's step infos carry no 'cost' (brake_env.cost)") from None
        self._running += cost
        for i in np.flatnonzero(dones):
            self.episode_costs.append(float(self._running[i]))
            self._running[i] = 0.0
        lam = self.lam
        shaped = ((np.asarray(rewards, dtype=np.float64) - lam * cost) / (1.0 + lam)).astype(np.float32)
        return obs, shaped, dones, infos

    def take_episode_costs(self) -> list[float]:
        """The finished landings' episode costs since the last call (then forgotten)."""
        out, self.episode_costs = self.episode_costs, []
        return out


def find_lagrangian(venv: VecEnv) -> LagrangianReward | None:
    """The :class:`LagrangianReward` in a stack of ``VecEnvWrapper`` s, or None."""
    while isinstance(venv, VecEnvWrapper):
        if isinstance(venv, LagrangianReward):
            return venv
        venv = venv.venv
    return None


def dual_step(lam: float, episode_cost: float, cost_limit: float, lr: float) -> float:
    """One projected dual-ascent step: ``max(0, lam + lr (episode_cost - cost_limit))``."""
    return max(0.0, lam + lr * (episode_cost - cost_limit))


class LagrangianCallback(BaseCallback):
    """After each rollout: lambda by dual ascent on the mean episode cost of the landings finished in
    it against ``cost_limit`` (per landing); ``train/lambda`` and ``train/episode_cost`` logged.

    Args:
        venv: the training env holding a :class:`LagrangianReward` (found in its wrapper stack).
        cost_limit: the budget d of expected cost per landing (>= 0).
        lr: the dual learning rate (> 0).
    """

    def __init__(self, venv: VecEnv, cost_limit: float, lr: float = DEFAULT_LR, verbose: int = 0):
        super().__init__(verbose)
        check_lagrangian(cost_limit, lr, 0.0)
        wrapper = find_lagrangian(venv)
        if wrapper is None:
            raise ValueError("LagrangianCallback: the training env has no LagrangianReward wrapper")
        self.wrapper, self.cost_limit, self.lr = wrapper, float(cost_limit), float(lr)
        self.last_episode_cost: float | None = None

    @property
    def lam(self) -> float:
        """The current multiplier (the wrapper's)."""
        return self.wrapper.lam

    def _on_step(self) -> bool:
        return True

    def update(self) -> float:
        """The dual step on the episode costs collected since the last one; returns lambda."""
        costs = self.wrapper.take_episode_costs()
        if costs:
            self.last_episode_cost = float(np.mean(costs))
            self.wrapper.lam = dual_step(self.wrapper.lam, self.last_episode_cost, self.cost_limit, self.lr)
        return self.wrapper.lam

    def _on_rollout_end(self) -> None:
        costs_seen = bool(self.wrapper.episode_costs)
        lam = self.update()
        self.logger.record("train/lambda", lam)
        if costs_seen:
            self.logger.record("train/episode_cost", self.last_episode_cost)

    def state(self) -> dict[str, Any]:
        """What ``model.json`` records: the settings and the current multiplier."""
        return {"cost_limit": self.cost_limit, "lr": self.lr, "lambda": self.lam,
                "last_episode_cost": self.last_episode_cost}  # fmt: skip


__all__ = [
    "DEFAULT_LR",
    "LAGRANGIAN_ALGOS",
    "LagrangianCallback",
    "LagrangianReward",
    "check_lagrangian",
    "dual_step",
    "find_lagrangian",
]
