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
  ``rul_true``, ``return``, ``cost`` (the safety cost, :mod:`brake_env.cost`);
* ``hums/alarm_rate``, ``hums/rul_est``, ``hums/rul_error`` (estimate minus truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from brake_env.wear import calibration

MEAN_KEYS = ("slip_rmse", "peak_slip", "time_above_high_slip_s", "rul_true", "return", "cost")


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


def sync_normalization(train_env, eval_env) -> None:
    """Copy the training env's ``VecNormalize`` statistics into the evaluation env's (if both have
    one), wherever each stack holds it: SB3's ``sync_envs_normalization`` needs the two stacks to
    match layer for layer, which a training-only wrapper (:class:`train.lagrangian.LagrangianReward`)
    breaks."""
    from copy import deepcopy

    from stable_baselines3.common.vec_env import VecEnvWrapper, VecNormalize

    def find(venv):
        while isinstance(venv, VecEnvWrapper):
            if isinstance(venv, VecNormalize):
                return venv
            venv = venv.venv
        return None

    src, dst = find(train_env), find(eval_env)
    if src is not None and dst is not None:
        dst.obs_rms, dst.ret_rms = deepcopy(src.obs_rms), deepcopy(src.ret_rms)


class ValidationEvalCallback(BaseCallback):
    """Every ``every`` steps: the deterministic policy on the validation set
    (:mod:`train.validation`: landings drawn from the training distribution at seeds 200000 + j,
    each on a new, a mid-life and a worn brake; never the test split), with the training
    normalization; logged under ``val/``; ``on_result(score)`` returning False stops training
    (:attr:`stopped`; a pruned tuning trial). A new best by :func:`train.validation.selection_key`
    calls ``on_best()`` (``brake train`` saves ``best/``). With ``edge_env`` (the edge set,
    :func:`train.validation.edge_vec_env` of split ``edge_split``, ``edge_landings`` aircraft
    per family) every pass with all validation
    landings usable also flies the edge set, recorded as the pass's ``edge``, and selection ranks
    those passes by it. The first evaluation at which every
    validation landing stopped with no lock is kept as :attr:`first_usable` (training steps and
    training wall seconds, evaluation time excluded): the time to a usable anti-skid."""

    def __init__(
        self,
        eval_env,
        every: int,
        on_best,
        landings: int | None = None,
        on_result=None,
        verbose: int = 0,
        edge_env=None,
        edge_split: str | None = None,
        edge_landings: int | None = None,
    ):
        from .validation import VALIDATION_LANDINGS, VALIDATION_WEAR

        super().__init__(verbose)
        self.eval_env, self.every, self.on_best, self.on_result = eval_env, every, on_best, on_result
        self.edge_env, self.edge_split = edge_env, edge_split  # the edge set (train.validation.edge_check)
        self.edge_landings = edge_landings
        self.stopped = False  # on_result asked to stop (a pruned tuning trial)
        self.landings = VALIDATION_LANDINGS if landings is None else landings
        self.wear = VALIDATION_WEAR
        self.best: tuple[float, float] | None = None
        self.next = every
        self.history: list[dict[str, Any]] = []
        self.first_usable: dict[str, float] | None = None
        self._t0: float | None = None
        self._eval_s = 0.0
        self.seconds_before = 0.0  # training seconds of the runs before a resume

    def state(self) -> dict[str, Any]:
        """What a checkpoint keeps so that a resumed run goes on with the same history and best."""
        import time

        now = self.seconds_before + (time.perf_counter() - self._t0 - self._eval_s if self._t0 is not None else 0.0)
        return {"history": self.history, "first_usable": self.first_usable, "best": self.best, "train_seconds": now}

    def restore(self, state: dict[str, Any] | None) -> None:
        """Go on from a checkpoint's :meth:`state` (None: nothing to restore)."""
        if state:
            self.history = list(state.get("history") or [])
            self.first_usable = state.get("first_usable")
            self.best = None if state.get("best") is None else tuple(state["best"])
            self.seconds_before = float(state.get("train_seconds") or 0.0)

    def _on_training_start(self) -> None:
        import time

        self._t0 = time.perf_counter()
        self.next = (self.num_timesteps // self.every + 1) * self.every if self.every else None

    def _on_step(self) -> bool:
        if self.every and self.next is not None and self.num_timesteps >= self.next:
            self.next += self.every
            res = self.evaluate()
            if self.on_result is not None and self.on_result({**res, "timesteps": int(self.num_timesteps)}) is False:
                self.stopped = True
                return False
        return True

    def evaluate(self) -> dict[str, Any]:
        import time

        from .validation import edge_summary, fly, fly_edge, model_predictor, score, selection_key

        t = time.perf_counter()
        sync_normalization(self.training_env, self.eval_env)

        predict = model_predictor(self.model)

        train_s = None if self._t0 is None else self.seconds_before + (t - self._t0 - self._eval_s)
        res = score(fly(predict, self.eval_env, self.landings, self.wear), self.wear)
        if self.edge_env is not None:  # flown where every validation landing is usable: it orders those
            res["edge"] = None
            if res["usable"]:
                sync_normalization(self.training_env, self.edge_env)
                lands = fly_edge(predict, self.edge_env, self.edge_split, self.edge_landings, self.wear)
                res["edge"] = edge_summary(lands, self.wear)
                self.logger.record("val/edge_usable_rate", res["edge"]["usable_rate"])
        self._eval_s += time.perf_counter() - t
        for k, v in res.items():
            if k not in ("by_wear", "edge"):
                self.logger.record(f"val/{k}", float(v))
        row = {"timesteps": int(self.num_timesteps), "train_seconds": train_s, **res}
        self.history.append(row)
        if res["usable"] and self.first_usable is None:
            self.first_usable = {"timesteps": int(self.num_timesteps), "train_seconds": train_s}
        if self.best is None or selection_key(res) > self.best:
            self.best = selection_key(res)
            self.on_best()
        return res
