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


class LandingMonitor:
    """The monitor of one wheel, landing by landing: the pipeline, the running landing's BCU samples
    and the health observation. :class:`HUMSWrapper` drives one over a single env, the batched SB3
    adapter (:class:`train.sb3_vec.BrakeSB3VecEnv`, ``health_obs=True``) one per sub-env: the same
    code, so the same reports and observations."""

    def __init__(self, pipeline: HUMSPipeline):
        self.pipeline = pipeline
        self.rows: list = []
        self.brake_id: int | None = None
        self.health = np.array([1.0, 0.0], dtype=np.float32)
        self.open = False  # a landing is being recorded and was not processed yet

    def record(self, t: float, v_meas: float, omega_meas: float, p_meas: float, current: float) -> None:
        """One control instant's BCU sample (time s, v m/s, omega rad/s, P Pa, servo current A)."""
        self.rows.append((t, v_meas, omega_meas, p_meas, current))

    def sync_brake(self, brake) -> None:
        """Follow the installed brake: a new one restarts the pipeline, a used one from its record."""
        if brake.landings == 0 or self.brake_id != id(brake) and self.pipeline.landings != brake.landings:
            if brake.landings == 0:
                self.pipeline.reset()
            else:
                self.pipeline.reset(gamma=brake.gamma, c_e=brake.energy, landings=brake.landings)
            mu0 = self.pipeline.detector.model_.expected_mu_b(self.pipeline.c_e)
            self.health = np.array([self.pipeline.rul, np.clip(mu0, 0.0, 1.0)], dtype=np.float32)
        self.brake_id = id(brake)

    def pending(self) -> bool:
        """Whether a landing cut short now would be processed (two samples or more recorded)."""
        return self.open and len(self.rows) >= 2

    def process(self, config) -> dict[str, Any]:
        """The HUMS report of the landing recorded so far (flown in ``config``); the recording is
        closed first, so that a failure cannot leave it to be processed again."""
        rows = np.array(self.rows)
        self.rows, self.open = [], False
        try:
            trace = SensorTrace(rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3], current=rows[:, 4])
        except ValueError as exc:  # (non-finite samples: nothing to estimate from)
            rep = self.pipeline.invalid_report(f"unusable trace: {exc}")
        else:
            rep = self.pipeline.process(trace, config, simulated=True)
        mu = rep.mu_b if np.isfinite(rep.mu_b) else float(self.health[1])
        self.health = np.array([rep.rul, np.clip(mu, 0.0, 1.0)], dtype=np.float32)
        return rep.to_dict()

    def begin(self, brake, sample: tuple[float, float, float, float, float]) -> None:
        """A landing starts on ``brake`` with its touchdown ``sample``."""
        self.sync_brake(brake)
        self.rows = [tuple(sample)]
        self.open = True

    def end(self, config, brake) -> dict[str, Any]:
        """The landing ended (its last sample recorded) on ``brake``: its report."""
        rep = self.process(config)
        self.brake_id = id(brake)
        return rep


def _sample(camp) -> tuple[float, float, float, float, float]:
    vm, wm, pm = camp.last_measurement
    return (camp.time, vm, wm, pm, camp.current)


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
        self.monitor = LandingMonitor(self.pipeline)

    def _obs(self, obs: np.ndarray) -> np.ndarray:
        if not self.health_obs:
            return obs
        return np.concatenate([np.asarray(obs, dtype=np.float32), self.monitor.health]).astype(np.float32)

    # ---- gym API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        # a landing cut short (e.g. by an outer TimeLimit) still wore the brake: the monitor sees it too
        mon = self.monitor
        pending = mon.pending()
        config = self.env.unwrapped.campaign.scenario.config  # (of the running landing)
        obs, info = self.env.reset(seed=seed, options=options)  # (a refused reset changes nothing)
        camp = self.env.unwrapped.campaign
        try:
            cut = mon.process(config) if pending else None
        finally:  # (whatever happened to the cut landing, the new one is recorded from its touchdown)
            mon.begin(camp.brake, _sample(camp))
        if cut is not None:
            info = {**info, "hums_interrupted": cut}
        return self._obs(obs), info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        camp = self.env.unwrapped.campaign
        self.monitor.record(*_sample(camp))
        if terminated or truncated:
            info = dict(info)
            info["hums"] = self.monitor.end(camp.scenario.config, camp.brake)
        return self._obs(obs), reward, terminated, truncated, info
