"""Action-mode wrappers that put the reference PID under the agent.

* :class:`SlipReferenceWrapper`: the agent chooses the slip reference,
  the PID tracks it (a "supervisor" action space);
* :class:`ResidualPIDWrapper`: the agent adds a residual to the PID's action.

Both validate the action before the PID's state moves (NaN/inf -> ``ValueError``
with nothing changed) and clip out-of-range actions to [-1, 1] like the env does.
The PID reads the newest BCU sample of the observation (the last 5 entries, so an
observation with ``history`` k works). With ``observe_pid_state`` (default: on for
``AircraftBrake-v1``, off for v0, whose observation stays the env's) two entries are
appended to the observation: the PID's integrator I and its derivative term
K_d D (filtered slip rate times the gain), both parts of the servo-current fraction
and clipped to [-1, 1]: the internal state an agent acting through the PID needs.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from brake_env.env import _action_value
from brake_env.kernels import N_OBS

from .pid import C_D, C_I, N_CSTATE, PIDParams, pid_update

N_PID_OBS = 2
"""Entries the PID's state adds to the observation (integrator, derivative term)."""


class _PIDUnder(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    def __init__(self, env: gym.Env, pid: PIDParams | None = None, observe_pid_state: bool | None = None):
        gym.ActionWrapper.__init__(self, env)
        base = env.unwrapped
        period = getattr(getattr(base, "sim", None), "control_period", 0.01)
        self.pid_params = pid or PIDParams(dt=period)
        self._g = self.pid_params.as_array()
        self._c = np.zeros(N_CSTATE)
        space = env.observation_space
        if not (isinstance(space, gym.spaces.Box) and len(space.shape) == 1 and space.shape[0] % N_OBS == 0):
            raise ValueError(f"the PID wrappers need the env's BCU observation (5 x history,), got {space}")
        self._obs = np.zeros(N_OBS, dtype=np.float32)
        if observe_pid_state is None:
            observe_pid_state = getattr(base, "version", 0) >= 1
        self.observe_pid_state = bool(observe_pid_state)
        if self.observe_pid_state:
            lo = np.concatenate([space.low, -np.ones(N_PID_OBS, np.float32)])
            hi = np.concatenate([space.high, np.ones(N_PID_OBS, np.float32)])
            self.observation_space = gym.spaces.Box(lo, hi, lo.shape, np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _observation(self, obs: np.ndarray) -> np.ndarray:
        self._obs[:] = obs[-N_OBS:]
        if not self.observe_pid_state:
            return obs
        kd = self._g[3]
        extra = np.array([self._c[C_I], kd * self._c[C_D]], dtype=np.float32)
        return np.concatenate([obs, np.clip(extra, -1.0, 1.0)])

    def reset(self, **kwargs) -> tuple[np.ndarray, dict]:
        obs, info = self.env.reset(**kwargs)
        self._c[:] = 0.0
        return self._observation(obs), info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = min(1.0, max(-1.0, _action_value(action)))
        obs, r, te, tr, info = self.env.step(self.action(a))
        return self._observation(obs), r, te, tr, info


class SlipReferenceWrapper(_PIDUnder):
    """Agent action in [-1, 1] -> slip reference in ``slip_range``, tracked by the PID.

    Args:
        env: an ``AircraftBrakeEnv`` (possibly wrapped).
        slip_range: (lambda_min, lambda_max) mapped from action -1 and +1.
        pid: PID gains (default :class:`PIDParams`).
        observe_pid_state: append the PID's integrator and derivative term to the observation
            (default: True on v1, False on v0).
    """

    def __init__(
        self,
        env: gym.Env,
        slip_range: tuple[float, float] = (0.0, 0.3),
        pid: PIDParams | None = None,
        observe_pid_state: bool | None = None,
    ):
        gym.utils.RecordConstructorArgs.__init__(
            self, slip_range=slip_range, pid=pid, observe_pid_state=observe_pid_state
        )
        super().__init__(env, pid, observe_pid_state)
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

    def __init__(
        self, env: gym.Env, scale: float = 0.5, pid: PIDParams | None = None, observe_pid_state: bool | None = None
    ):
        gym.utils.RecordConstructorArgs.__init__(self, scale=scale, pid=pid, observe_pid_state=observe_pid_state)
        super().__init__(env, pid, observe_pid_state)
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be finite and > 0, got {scale}")
        self.scale = float(scale)

    def action(self, a) -> np.ndarray:
        base = pid_update(self._c, self._g, self._obs, self._g[0])
        return np.array([min(1.0, max(-1.0, base + self.scale * float(a)))], dtype=np.float32)
