"""Reference slip-tracking PID anti-skid (paper 2.4, spec 5).

u = u_ff + K_p e + I + D, e = lambda_ref - lambda_meas, the output u in
[u_min, u_max] the servo current as a fraction of i_max (action = 2u - 1).

* anti-windup by conditional integration (the integrator stops when the output
  saturates in the direction the error pushes) and a clamp of I;
* derivative on the measured slip (no kick on reference changes), filtered
  by a first-order low-pass of time constant tau_d;
* output saturation to [u_min, u_max];
* gain scheduling on the reference speed (the slip dynamics scale as 1/v_a);
* low-speed release: below v_release the slip loop is released (slip is
  ill-conditioned there); the output holds its last value.

The controller sees only the BCU observation (spec 6). The same compiled
``pid_update`` drives the Python policy and the compiled fast path, so both
produce identical actions.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass

import numba as nb
import numpy as np

from brake_env import kernels as K
from brake_env.model import SPEED_SCALE

CONTROLLER_LAYOUT = K.SlotLayout("PID controller state")
"""The controller state vector ``c`` (``C_*``) of :func:`pid_update`."""
C_I = CONTROLLER_LAYOUT.slot("C_I", "integrator term")
C_D = CONTROLLER_LAYOUT.slot("C_D", "filtered slip derivative, 1/s")
C_LAM_PREV = CONTROLLER_LAYOUT.slot("C_LAM_PREV", "slip of the previous sample")
C_U = CONTROLLER_LAYOUT.slot("C_U", "last output in [u_min, u_max]")
C_INIT = CONTROLLER_LAYOUT.slot("C_INIT", "1 once the first sample set C_LAM_PREV")
N_CSTATE = CONTROLLER_LAYOUT.size


@dataclass(frozen=True)
class PIDParams:
    """Gains and limits of the reference anti-skid.

    Attributes:
        slip_ref: lambda_ref, the tracked slip *(assumed: below the friction peak of
            every runway of the pool, snow's 0.06 excepted where the curve is flat)*.
        kp: proportional gain, 1/slip.
        ki: integral gain, 1/(slip s).
        kd: derivative gain, s/slip.
        tau_d: derivative filter time constant, s.
        u_ff: feed-forward output (servo-current fraction).
        u_min, u_max: output saturation (servo-current fraction).
        v_release: low-speed release speed, m/s.
        dt: controller sample period, s (the env's control period).
        schedule_speed: below this reference speed, m/s, the gains scale with
            v/schedule_speed: the slip dynamics' gain grows as 1/v_a, so fixed gains
            would make the loop oscillate and lock the wheel at low speed.
        schedule_min: lower bound of that gain factor.
    """

    slip_ref: float = 0.07
    kp: float = 0.4
    ki: float = 6.0
    kd: float = 0.005
    tau_d: float = 0.02
    u_ff: float = 0.05
    u_min: float = 0.0
    u_max: float = 1.0
    v_release: float = 3.0
    dt: float = 0.01
    schedule_speed: float = 25.0
    schedule_min: float = 0.1

    def as_array(self) -> np.ndarray:
        return np.array(astuple(self), dtype=np.float64)


_JIT = dict(cache=True)


@nb.njit(**_JIT, inline="always")
def pid_update(c, g, obs, slip_ref):
    """One PID sample; ``c`` state, ``g`` PIDParams array, ``obs`` the BCU observation.

    ``slip_ref`` overrides g[0] (slip-reference action mode). Returns the action in [-1, 1].
    """
    kp, ki, kd, tau_d, u_ff, u_min, u_max, v_rel, dt = g[1], g[2], g[3], g[4], g[5], g[6], g[7], g[8], g[9]
    lam = float(obs[K.OBS_SLIP])
    v = float(obs[K.OBS_SPEED]) * SPEED_SCALE
    if c[C_INIT] == 0.0:
        c[C_LAM_PREV] = lam
        c[C_INIT] = 1.0
    if v < v_rel:
        return 2.0 * c[C_U] - 1.0
    sched = min(1.0, max(g[11], v / g[10]))
    kp *= sched
    ki *= sched
    kd *= sched
    e = slip_ref - lam
    d_raw = -(lam - c[C_LAM_PREV]) / dt
    c[C_LAM_PREV] = lam
    c[C_D] += dt / (tau_d + dt) * (d_raw - c[C_D])
    u_unsat = u_ff + kp * e + c[C_I] + kd * c[C_D]
    if not ((u_unsat >= u_max and e > 0.0) or (u_unsat <= u_min and e < 0.0)):
        c[C_I] = min(max(c[C_I] + ki * e * dt, -1.0), 1.0)
    u = min(max(u_ff + kp * e + c[C_I] + kd * c[C_D], u_min), u_max)
    c[C_U] = u
    return 2.0 * u - 1.0


@nb.njit(**_JIT)
def pid_update_batch(C, g, obs, slip_refs, out):
    """:func:`pid_update` for every row: PID states ``C`` (n, N_CSTATE), observations ``obs`` (n, 5),
    slip references ``slip_refs`` (n,); the actions into ``out`` (n,). Row i is bit for bit the
    scalar call (the same compiled function), which the batched SB3 adapter's slip and residual
    modes rely on."""
    for i in range(C.shape[0]):
        out[i] = pid_update(C[i], g, obs[i], slip_refs[i])


class PIDPolicy:
    """The reference PID as a policy callable ``obs -> action`` (float32 array of shape (1,)).

    Stateful: call :meth:`reset` at every env reset (``PIDPolicy`` detects a new
    landing by itself when the observed speed jumps up, but an explicit reset is
    clearer). Takes one observation: the BCU sample (5,) or, from an env with ``history`` k,
    the (5 k,) stack, whose newest sample (the last 5 entries) it reads; for vector envs keep
    one policy per sub-env.
    """

    def __init__(self, params: PIDParams | None = None):
        self.params = params or PIDParams()
        self._g = self.params.as_array()
        self._c = np.zeros(N_CSTATE)
        self._last_speed = -1.0

    def reset(self) -> None:
        self._c[:] = 0.0
        self._last_speed = -1.0

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 1 or obs.shape[0] == 0 or obs.shape[0] % K.N_OBS:
            raise ValueError(
                f"PIDPolicy expects one observation of shape ({K.N_OBS},) or ({K.N_OBS} k,), got {obs.shape}"
            )
        if obs.shape[0] != K.N_OBS:
            obs = obs[-K.N_OBS :]
        if obs[K.OBS_SPEED] > self._last_speed + 0.1 and self._last_speed >= 0.0:
            self.reset()
        self._last_speed = float(obs[K.OBS_SPEED])
        a = pid_update(self._c, self._g, obs, self._g[0])
        return np.array([a], dtype=np.float32)

    # SB3-style interface so that evaluation code can treat it like a model
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self(obs), state
