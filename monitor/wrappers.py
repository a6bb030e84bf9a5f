"""``HUMSWrapper``: the HUMS pipeline on a live :class:`brake_env.AircraftBrakeEnv`.

The wrapper records the BCU measurements of every control instant
(``env.unwrapped.campaign.last_measurement``: v_meas, omega_meas, P_meas in SI, and the servo
current the BCU commanded, for the sensor checks)
whatever chooses the actions (PID, random, an SB3 agent), runs
:class:`monitor.HUMSPipeline` at the end of every landing and puts the
landing report into ``info["hums"]`` (a dict, see :class:`monitor.LandingReport`).
A landing cut short before it ended (a ``TimeLimit`` outside this wrapper, a
``reset()`` mid-landing) is processed at that reset, its report in the reset's
``info["hums_interrupted"]``, so that the estimated wear follows the true wear.

The pipeline follows the brake: a new brake (``reset(seed=...)``, a new
profile, end-of-life replacement) restarts it from gamma = 0, c_e = 0 with an
empty window; a used brake installed through ``options["brake_state"]`` starts
from that brake's record (its gamma and energy, as a maintenance log would
give them) with an empty window.

The traces are the kit's own BCU's (``process(..., simulated=True)``): a simulated sensor fault,
however large, gives a report with ``sensor_fault=True`` (or ``valid=False`` and the reason),
never an exception, and the wrapper's state is never left half-updated: a landing's samples are
handed to the pipeline and cleared in one step, and a reset the env refuses (a bad option)
keeps the running landing's samples for the next reset.

``health_obs=True`` appends [RUL, mean mu_b_hat] of the last landing to the
observation (before the first landing: RUL of the brake record and the
nominal model's expected mu_b at its c_e), for health-aware control.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .pipeline import HUMSPipeline, SensorTrace


class HUMSWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Run the HUMS pipeline after every landing; report in ``info["hums"]``.

    Args:
        env: an ``AircraftBrakeEnv`` (possibly wrapped).
        pipeline: the pipeline to use (default: ``HUMSPipeline()``, shipped GMM).
        health_obs: append [RUL, mean mu_b_hat] (both in [0, 1]) to the observation.
    """

    def __init__(self, env: gym.Env, pipeline: HUMSPipeline | None = None, health_obs: bool = False):
        gym.utils.RecordConstructorArgs.__init__(self, pipeline=pipeline, health_obs=health_obs)
        gym.Wrapper.__init__(self, env)
        if not hasattr(env.unwrapped, "campaign") or not hasattr(env.unwrapped.campaign, "last_measurement"):
            raise ValueError("HUMSWrapper needs a brake_env AircraftBrakeEnv (env.unwrapped.campaign.last_measurement)")
        self.pipeline = pipeline or HUMSPipeline(model=env.unwrapped.campaign.model)
        self.health_obs = bool(health_obs)
        if self.health_obs:
            base = env.observation_space
            if not isinstance(base, spaces.Box) or len(base.shape) != 1:
                raise ValueError("health_obs needs a 1-D Box observation space")
            self.observation_space = spaces.Box(
                np.concatenate([base.low, [0.0, 0.0]]).astype(np.float32),
                np.concatenate([base.high, [1.0, 1.0]]).astype(np.float32),
                (base.shape[0] + 2,),
                np.float32,
            )
        self._rows: list[tuple[float, float, float, float, float]] = []
        self._brake_id: int | None = None
        self._health = np.array([1.0, 0.0], dtype=np.float32)
        self._open = False  # a landing is being recorded and was not processed yet

    # ---- helpers ----------------------------------------------------------------------
    def _record(self) -> None:
        camp = self.env.unwrapped.campaign
        vm, wm, pm = camp.last_measurement
        self._rows.append((camp.time, vm, wm, pm, camp.current))

    def _sync_brake(self) -> None:
        camp = self.env.unwrapped.campaign
        brake = camp.brake
        if brake.landings == 0 or self._brake_id != id(brake) and self.pipeline.landings != brake.landings:
            if brake.landings == 0:
                self.pipeline.reset()
            else:
                self.pipeline.reset(gamma=brake.gamma, c_e=brake.energy, landings=brake.landings)
            mu0 = self.pipeline.detector.model_.expected_mu_b(self.pipeline.c_e)
            self._health = np.array([self.pipeline.rul, np.clip(mu0, 0.0, 1.0)], dtype=np.float32)
        self._brake_id = id(brake)

    def _obs(self, obs: np.ndarray) -> np.ndarray:
        if not self.health_obs:
            return obs
        return np.concatenate([np.asarray(obs, dtype=np.float32), self._health]).astype(np.float32)

    def _process(self, config) -> dict[str, Any]:
        """The HUMS report of the landing recorded so far (flown in ``config``); the recording is
        closed first, so that a failure cannot leave it to be processed again."""
        rows = np.array(self._rows)
        self._rows, self._open = [], False
        try:
            trace = SensorTrace(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], current=rows[:, 4])
        except ValueError as exc:  # (non-finite samples: nothing to estimate from)
            rep = self.pipeline.invalid_report(f"unusable trace: {exc}")
        else:
            rep = self.pipeline.process(trace, config, simulated=True)
        mu = rep.mu_b if np.isfinite(rep.mu_b) else float(self._health[1])
        self._health = np.array([rep.rul, np.clip(mu, 0.0, 1.0)], dtype=np.float32)
        return rep.to_dict()

    # ---- gym API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        # a landing cut short (e.g. by an outer TimeLimit) still wore the brake: the monitor sees it too
        pending = self._open and len(self._rows) >= 2
        config = self.env.unwrapped.campaign.scenario.config  # (of the running landing)
        obs, info = self.env.reset(seed=seed, options=options)  # (a refused reset changes nothing)
        try:
            cut = self._process(config) if pending else None
        finally:  # (whatever happened to the cut landing, the new one is recorded from its touchdown)
            self._sync_brake()
            self._rows = []
            self._record()
            self._open = True
        if cut is not None:
            info = {**info, "hums_interrupted": cut}
        return self._obs(obs), info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._record()
        if terminated or truncated:
            info = dict(info)
            info["hums"] = self._process(self.env.unwrapped.campaign.scenario.config)
            self._brake_id = id(self.env.unwrapped.campaign.brake)
        return self._obs(obs), reward, terminated, truncated, info
