"""Action-mode wrappers that put the reference PID under the agent.

* :class:`SlipReferenceWrapper`: the agent chooses the slip reference,
  the PID tracks it (a "supervisor" action space);
* :class:`ResidualPIDWrapper`: the agent adds a residual to the PID's action.

Both keep the observation of the wrapped env, validate the action before the
PID's state moves (NaN/inf -> ``ValueError`` with nothing changed) and clip
out-of-range actions to [-1, 1] like the env does.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from brake_env.env import _action_value

from .pid import N_CSTATE, PIDParams, pid_update


class _PIDUnder(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    def __init__(self, env: gym.Env, pid: PIDParams | None = None):
        gym.ActionWrapper.__init__(self, env)
        base = env.unwrapped
        period = getattr(getattr(base, "sim", None), "control_period", 0.01)
        self.pid_params = pid or PIDParams(dt=period)
        self._g = self.pid_params.as_array()
        self._c = np.zeros(N_CSTATE)
        self._obs = np.zeros(env.observation_space.shape, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, **kwargs) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(**kwargs)
        self._c[:] = 0.0
        self._obs[:] = obs
        return obs, info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = min(1.0, max(-1.0, _action_value(action)))
        obs, r, te, tr, info = self.env.step(self.action(a))
        self._obs[:] = obs
        return obs, r, te, tr, info


class SlipReferenceWrapper(_PIDUnder):
    """Agent action in [-1, 1] -> slip reference in ``slip_range``, tracked by the PID.

    Args:
        env: an ``AircraftBrakeEnv`` (possibly wrapped).
        slip_range: (lambda_min, lambda_max) mapped from action -1 and +1.
        pid: PID gains (default :class:`PIDParams`).
    """

    def __init__(self, env: gym.Env, slip_range: tuple[float, float] = (0.0, 0.3), pid: PIDParams | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, slip_range=slip_range, pid=pid)
        super().__init__(env, pid)
        lo, hi = slip_range
        if not (0.0 <= lo < hi <= 1.0):
            raise ValueError(f"slip_range must satisfy 0 <= lo < hi <= 1, got {slip_range}")
        self.slip_range = (float(lo), float(hi))

    def slip_reference(self, a: float) -> float:
        lo, hi = self.slip_range
        return lo + 0.5 * (a + 1.0) * (hi - lo)

    def action(self, a) -> np.ndarray:
        ref = self.slip_reference(float(a))
        return np.array([pid_update(self._c, self._g, self._obs, ref)], dtype=np.float32)


class ResidualPIDWrapper(_PIDUnder):
    """Env action = clip(PID action + ``scale`` * agent action, -1, 1).

    With a zero agent action the closed loop is exactly the reference PID.
    """

    def __init__(self, env: gym.Env, scale: float = 0.5, pid: PIDParams | None = None):
        gym.utils.RecordConstructorArgs.__init__(self, scale=scale, pid=pid)
        super().__init__(env, pid)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0, got {scale}")
        self.scale = float(scale)

    def action(self, a) -> np.ndarray:
        base = pid_update(self._c, self._g, self._obs, self._g[0])
        return np.array([min(1.0, max(-1.0, base + self.scale * float(a)))], dtype=np.float32)
