"""SB3 callbacks of the kit: per-landing metrics into the training logger (TensorBoard, CSV, stdout).

:class:`LandingMetricsCallback` works with any SB3 algorithm and any of the kit's training envs:
it reads the landing summary the env puts into the ``info`` of a landing's last step
(``info["landing"]``, from the batched adapter :class:`train.sb3_vec.BrakeSB3VecEnv` as from a
``DummyVecEnv`` of single envs) and, under :class:`monitor.HUMSWrapper`, the monitor's report
(``info["hums"]``). Every ``log_every`` landings (and at each rollout end if that came first) it
records the means since the last record under ``landing/...`` and ``hums/...``:

* ``landing/stop_rate``, ``lock_rate``, ``time_limit_rate``, ``low_speed_lock_rate``;
* ``landing/stopping_distance_m``, ``stopping_time_s`` (stopped landings only), ``slip_rmse``,
  ``peak_slip``, ``time_above_high_slip_s``, ``brake_life_used_pct``, ``tire_life_used_pct``,
  ``rul_true``, ``return``;
* ``hums/alarm_rate``, ``hums/rul_est``, ``hums/rul_error`` (estimate minus truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from brake_env.wear import calibration

MEAN_KEYS = ("slip_rmse", "peak_slip", "time_above_high_slip_s", "rul_true", "return")


class LandingMetricsCallback(BaseCallback):
    """Log per-landing metrics (see the module docstring) every ``log_every`` landings."""

    def __init__(self, log_every: int = 64, verbose: int = 0):
        super().__init__(verbose)
        if not (isinstance(log_every, int) and log_every >= 1):
            raise ValueError(f"log_every must be an integer >= 1, got {log_every!r}")
        self.log_every = log_every
        self._landings: list[dict[str, Any]] = []
        self._hums: list[dict[str, Any]] = []
        self._gamma_f = float(calibration()["gamma_f"])
        self.landings_seen = 0

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            land = info.get("landing")
            if land is not None:
                self._landings.append(land)
                self.landings_seen += 1
                if "hums" in info:
                    self._hums.append({**info["hums"], "rul_true": land["rul_true"]})
        if len(self._landings) >= self.log_every:
            self.record()
        return True

    def _on_rollout_end(self) -> None:
        if self._landings:
            self.record()

    def record(self) -> None:
        """Write the means of the landings collected since the last record into the logger."""
        ls, n = self._landings, len(self._landings)
        log = self.logger.record
        log("landing/count", n)
        log("landing/stop_rate", sum(bool(x["stopped"]) for x in ls) / n)
        log("landing/lock_rate", sum(bool(x["locked"]) for x in ls) / n)
        log("landing/time_limit_rate", sum(x["end_reason"] == "time_limit" for x in ls) / n)
        log("landing/low_speed_lock_rate", sum(bool(x["low_speed_lock"]) for x in ls) / n)
        stopped = [x for x in ls if x["stopped"]]
        if stopped:
            log("landing/stopping_distance_m", float(np.mean([x["stopping_distance_m"] for x in stopped])))
            log("landing/stopping_time_s", float(np.mean([x["stopping_time_s"] for x in stopped])))
        for k in MEAN_KEYS:
            log(f"landing/{k}", float(np.mean([x[k] for x in ls])))
        log("landing/brake_life_used_pct", 100.0 * float(np.mean([x["wear_gamma"] for x in ls])) / self._gamma_f)
        log("landing/tire_life_used_pct", 100.0 * float(np.mean([x.get("tire_wear", 0.0) for x in ls])))
        if self._hums:
            hs = self._hums
            log("hums/alarm_rate", sum(bool(h["flag"]) for h in hs) / len(hs))
            log("hums/rul_est", float(np.mean([h["rul"] for h in hs])))
            log("hums/rul_error", float(np.mean([h["rul"] - h["rul_true"] for h in hs])))
        self._landings, self._hums = [], []


def test_split_eval_env(settings: dict, seed: int):
    """The 32 test scenarios as one batched SB3 VecEnv (sub-env i flies scenario i), in the training
    settings' env version and history, reseeded with ``seed`` before every evaluation."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from brake_env.params import SCENARIO_NAMES
    from train.sb3_vec import BrakeSB3VecEnv

    from .common import make_env

    env = settings.get("env", "v0")
    kw = {} if settings.get("history") is None else {"history": settings["history"]}
    health = bool(settings.get("health_obs"))
    if settings["action_mode"] == "direct" and not health:
        venv = VecMonitor(
            BrakeSB3VecEnv(len(SCENARIO_NAMES), version=int(env[1:]), scenario=list(SCENARIO_NAMES), **kw)
        )
    else:
        from stable_baselines3.common.vec_env import DummyVecEnv

        fns = [
            lambda s=s: make_env(settings["action_mode"], env, health_obs=health, scenario=s, **kw)
            for s in SCENARIO_NAMES
        ]
        venv = VecMonitor(DummyVecEnv(fns))
    if settings["normalize"]:
        venv = VecNormalize(venv, training=False, norm_reward=False)
    return venv


class TestSplitEvalCallback(BaseCallback):
    """Every ``every`` steps: the deterministic policy on the 32 test scenarios (one landing each,
    evaluation seed ``seed``, the training normalization), logged under ``eval/``; on a new best
    mean return ``on_best()`` is called (brake-train saves ``best/``)."""

    def __init__(self, eval_env, every: int, seed: int, on_best, verbose: int = 0):
        super().__init__(verbose)
        self.eval_env, self.every, self.seed, self.on_best = eval_env, every, seed, on_best
        self.best = -np.inf
        self.next = every
        self.history: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        if self.every and self.num_timesteps >= self.next:
            self.next += self.every
            self.evaluate()
        return True

    def evaluate(self) -> dict[str, float]:
        from stable_baselines3.common.vec_env import VecNormalize, sync_envs_normalization

        if isinstance(self.eval_env, VecNormalize):
            sync_envs_normalization(self.training_env, self.eval_env)
        env = self.eval_env
        env.seed(self.seed)
        obs = env.reset()
        n = env.num_envs
        done = np.zeros(n, bool)
        ret = np.zeros(n)
        lands: list[dict | None] = [None] * n
        state, start = None, np.ones(n, bool)  # the LSTM state of a recurrent policy
        while not done.all():
            act, state = self.model.predict(obs, state=state, episode_start=start, deterministic=True)
            obs, r, d, infos = env.step(act)
            start = d
            ret += np.where(done, 0.0, r if not isinstance(env, VecNormalize) else env.get_original_reward())
            for i in np.flatnonzero(d & ~done):
                lands[i] = infos[i].get("landing")
            done |= d
        stopped = [x for x in lands if x and x["stopped"]]
        res = {
            "mean_return": float(ret.mean()),
            "stop_rate": len(stopped) / n,
            "lock_rate": sum(bool(x and x["locked"]) for x in lands) / n,
            "stopping_distance_m": float(np.mean([x["stopping_distance_m"] for x in stopped])) if stopped else np.nan,
        }
        for k, v in res.items():
            self.logger.record(f"eval/{k}", v)
        self.history.append({"timesteps": int(self.num_timesteps), **res})
        if res["mean_return"] > self.best:
            self.best = res["mean_return"]
            self.on_best()
        return res
