"""A runway-adaptive classical anti-skid: the reference PID with a peak-seeking slip reference.

The fixed reference lambda_ref = 0.07 of the paper's PID is close to the friction peak of asphalt,
concrete and snow, but far below it on dry cobblestone (peak at slip 0.40) and wet cobblestone.
:class:`PeakSeekingPolicy` moves the reference with a **perturb-and-observe** extremum seeker (the
hill-climbing law of maximum-power-point trackers, applied to the braking friction):

* every ``window`` seconds the mean deceleration of the window, a = (v_ref(start) - v_ref(end)) /
  window, measures the friction mu ~ a / g the last reference gave (averaging over the window
  keeps the sensor noise of v_ref at ~0.014 in mu for 0.5 s);
* the reference then steps by ``step``: up again only if the last step up raised mu by more
  than ``epsilon``; back up if the last step down lost more than ``epsilon``; otherwise down.
  On a flat curve (ice, snow's plateau) it therefore drifts down to the low end, where the tire
  slips least; on a rising curve it climbs until the gain per step falls below ``epsilon``;
* protections: below ``v_min`` the reference returns to the PID's 0.07 (the slip dynamics
  speed up as 1/v and the window's friction estimate degrades); when the measured slip runs
  ``lock_margin`` above the reference, the reference drops two steps and the PID integrator is
  scaled by ``release`` so that the pressure falls at once.

The controller sees only the BCU observation (the newest sample of an observation with history).
It is deterministic given the observations. ``step``, ``window`` and ``lock_margin`` were chosen
by ``brake fit adaptive`` (a grid scored on 128 validation landings from the training
split, never on the test scenarios; ``--check`` verifies the defaults are still its best): step
0.02 (was 0.03), window 0.3 s (was 0.5 s), lock margin 0.1 (was 0.05). Measured on the 32 test
scenarios: ``brake benchmark --agent pid-adaptive`` (docs/benchmark.md, the README's table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brake_env import kernels as K
from brake_env.model import SPEED_SCALE
from brake_env.params import GRAVITY, check_fields

from .pid import C_I, N_CSTATE, PIDParams, pid_update


@dataclass(frozen=True)
class PeakSeekingParams:
    """Settings of the peak-seeking reference (see the module docstring).

    Attributes:
        start: reference at touchdown and below ``v_min`` (the PID's lambda_ref).
        step: reference step per window.
        window: observation window, s.
        epsilon: friction gain (mu) a step up must bring to continue up.
        low, high: bounds of the reference.
        v_min: below this reference speed, m/s, the reference returns to ``start``.
        lock_margin: measured slip above reference + this: back off.
        release: factor on the PID integrator when backing off.
    """

    start: float = 0.07
    step: float = 0.02
    window: float = 0.3
    epsilon: float = 0.01
    low: float = 0.05
    high: float = 0.4
    v_min: float = 8.0
    lock_margin: float = 0.1
    release: float = 0.5

    def __post_init__(self) -> None:
        check_fields(
            self,
            {
                "start": (0, 1),
                "step": (0, 0.5, "("),
                "window": (0, 10, "("),
                "epsilon": (0, 1),
                "low": (0, 1),
                "high": (0, 1),
                "v_min": (0, 100),
                "lock_margin": (0, 1, "("),
                "release": (0, 1),
            },
        )
        if not self.low <= self.start <= self.high:
            raise ValueError(f"PeakSeekingParams: need low <= start <= high, got {self.low}, {self.start}, {self.high}")


class PeakSeekingPolicy:
    """The reference PID tracking a peak-seeking slip reference: ``policy(obs) -> action``.

    Call :meth:`reset` at every landing (like :class:`baselines.PIDPolicy`, a jump up of the
    observed speed also starts a new landing). ``reference`` is the slip reference in use.
    """

    def __init__(self, params: PeakSeekingParams | None = None, pid: PIDParams | None = None):
        self.params = params or PeakSeekingParams()
        self.pid_params = pid or PIDParams()
        self._g = self.pid_params.as_array()
        self._c = np.zeros(N_CSTATE)
        self._window_steps = max(1, int(round(self.params.window / self.pid_params.dt)))
        self.reset()

    def reset(self) -> None:
        self._c[:] = 0.0
        self.reference = self.params.start
        self._direction = 1.0
        self._v_start: float | None = None
        self._n = 0
        self._mu_prev: float | None = None
        self._last_speed = -1.0

    def _back_off(self, v: float) -> None:
        p = self.params
        self.reference = max(p.low, self.reference - 2.0 * p.step)
        self._direction = -1.0
        self._mu_prev = None
        self._n, self._v_start = 0, v
        self._c[C_I] *= p.release

    def _window_end(self, v: float) -> None:
        p = self.params
        mu = (self._v_start - v) / (self._n * self.pid_params.dt) / GRAVITY  # mean deceleration / g
        if v > p.v_min:
            if self._mu_prev is not None:
                gain = mu - self._mu_prev
                if self._direction > 0:
                    self._direction = 1.0 if gain > p.epsilon else -1.0
                else:
                    self._direction = 1.0 if gain < -p.epsilon else -1.0
            self.reference = min(p.high, max(p.low, self.reference + self._direction * p.step))
        self._mu_prev = mu
        self._n, self._v_start = 0, v

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.ndim != 1 or obs.shape[0] == 0 or obs.shape[0] % K.N_OBS:
            raise ValueError(f"PeakSeekingPolicy expects one observation of shape (5 k,), got {obs.shape}")
        o = obs[-K.N_OBS :]
        if o[K.OBS_SPEED] > self._last_speed + 0.1 and self._last_speed >= 0.0:
            self.reset()
        self._last_speed = float(o[K.OBS_SPEED])
        p = self.params
        v = float(o[K.OBS_SPEED]) * SPEED_SCALE
        lam = float(o[K.OBS_SLIP])
        if self._v_start is None:
            self._v_start = v
        self._n += 1
        if v < p.v_min:
            self.reference = min(self.reference, p.start)
        if lam > self.reference + p.lock_margin and v > p.v_min:
            self._back_off(v)
        elif self._n >= self._window_steps:
            self._window_end(v)
        return np.array([pid_update(self._c, self._g, o, self.reference)], dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return self(obs), state
