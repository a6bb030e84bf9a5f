"""The safety-cost channel: a per-step ``info["cost"]`` in the Safety-Gymnasium convention.

A constrained formulation of the landing (maximize the return subject to an expected landing cost
at most a budget; :mod:`train.lagrangian` trains it with a PPO-Lagrangian) needs, besides the
reward, a non-negative cost of every step. The cost of a step is

* ``lock`` on the step the wheel locks (the landing's ``"locked"`` termination);
* ``overrun`` on the step the aircraft passes the runway end (``runway_length``; not terminal);
* ``high_slip_per_s`` times the control period for each control step whose true slip is above
  :data:`brake_env.kernels.HIGH_SLIP` (0.3), the steps the kernel counts in the landing's
  ``time_above_high_slip_s``;

so that, with the default weights of :data:`COST`, the cost of a landing is its locks + overruns +
seconds above slip 0.3. It is computed from the state the env already keeps (the kernel's
``S_OVERRUN`` flag and ``S_HIGH_SLIP_T`` clock, before and after the step, and the status): the
physics, the rewards and the observations are untouched. The single env, the batched vector env
and the SB3 adapter compute it with the same floating-point operations, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels as K


@dataclass(frozen=True)
class CostSpec:
    """Weights of the safety cost (see the module docstring); each >= 0.

    Attributes:
        lock: cost of the step the wheel locks (one per lock), dimensionless.
        overrun: cost of the step the aircraft passes the runway end (one per landing at most).
        high_slip_per_s: cost per second with the true slip above ``HIGH_SLIP``, 1/s (charged
            ``high_slip_per_s * dt_ctrl`` on each such control step, dt_ctrl = 0.01 s by default).
    """

    lock: float = 1.0
    overrun: float = 1.0
    high_slip_per_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("lock", "overrun", "high_slip_per_s"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"CostSpec.{name} must be a finite number >= 0, got {v!r}")

    @property
    def high_slip(self) -> float:
        """The slip above which time costs (the kernel's :data:`~brake_env.kernels.HIGH_SLIP`)."""
        return K.HIGH_SLIP

    def step_cost(self, locked: bool, overran: float, high_slip_s: float) -> float:
        """Cost of one step: ``locked`` (it locked the wheel), ``overran`` (1.0 if it passed the runway
        end, else 0.0), ``high_slip_s`` (its seconds above high slip: dt_ctrl or 0.0)."""
        return (self.lock if locked else 0.0) + self.overrun * overran + self.high_slip_per_s * high_slip_s

    def landing_terms(self, locked: bool, overrun: bool, time_above_high_slip_s: float) -> dict[str, float]:
        """The cost of a landing split into its parts (their sum is the landing's cost, the sum of its
        step costs up to rounding)."""
        return {
            "lock": self.lock if locked else 0.0,
            "overrun": self.overrun if overrun else 0.0,
            "high_slip": self.high_slip_per_s * float(time_above_high_slip_s),
        }


COST = CostSpec()
"""The cost weights of the env (``info["cost"]``): 1 per lock, 1 per overrun, 1 per second above slip 0.3."""
COST_WEIGHTS = np.array([COST.lock, COST.overrun, COST.high_slip_per_s])
COST_WEIGHTS.setflags(write=False)
"""The weights of :data:`COST` as the compiled step reads them (:func:`brake_env.kernels.step_cost`)."""

__all__ = ["COST", "COST_WEIGHTS", "CostSpec"]
