"""The validation set: what training, model selection and tuning score on, never the test split.

The benchmark's 32 test scenarios are flown only by ``brake eval`` and ``brake benchmark`` at the
end. Everything that *chooses* (the periodic evaluation during ``brake train`` and its ``best/``
model, the time to a usable anti-skid, every ``brake sweep`` trial) flies the **validation
landings** instead:

* landing ``j`` (``j = 0 .. landings - 1``) is reset with seed ``200000 + j``
  (:data:`VALIDATION_SEED_BASE`; training seeds are small, the benchmark's test seeds are
  100000 + 100 s + e), so the env draws its scenario from the **training** distribution of its
  split (on ``v1``: randomized mass and runway friction, never one of the 32 test scenarios);
* each landing is flown on a new, a mid-life and a worn brake (:data:`VALIDATION_WEAR`,
  the benchmark's three wear states, installed with the ``wear_fraction`` reset option), so
  the set has ``3 x landings`` landings (96 by default), the same scenario at each wear.

On ``v0`` (whose task trains on the paper's 32 scenarios themselves) the training distribution
*is* the test pool: validation landings there are those scenarios at other seeds, and only the
randomized splits (``v1``) keep the test scenarios out of training altogether.

The score of a validation run (:func:`score`): ``mean_return``, ``stop_rate``, ``lock_rate``,
``usable_rate`` (stopped and no lock), ``usable`` (every landing stopped and none locked),
``stopping_distance_m`` (the mean over **stopped** landings only) and the same per wear state.
Model selection ranks by ``(usable_rate, mean_return)``: a model that stops more landings
without a lock wins, the return breaks ties.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

VALIDATION_SEED_BASE = 200_000
"""Reset seed of validation landing j: 200000 + j."""

VALIDATION_WEAR = (0.0, 0.5, 0.9)
"""The wear fractions every validation landing is flown at (new, mid-life, worn brake)."""

VALIDATION_LANDINGS = 32
"""Validation landings (reset seeds) per wear state by default."""


def validation_set(
    landings: int = VALIDATION_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR
) -> tuple[tuple[int, float], ...]:
    """The (reset seed, wear fraction) of every validation landing, wear-major."""
    if not (isinstance(landings, int | np.integer) and not isinstance(landings, bool) and landings >= 1):
        raise ValueError(f"validation landings must be an integer >= 1, got {landings!r}")
    if not wear or any(not (0.0 <= float(w) < 1.0) for w in wear):
        raise ValueError(f"validation wear fractions must be in [0, 1), got {tuple(wear)!r}")
    return tuple((VALIDATION_SEED_BASE + j, float(w)) for w in wear for j in range(int(landings)))


def env_kwargs(settings: dict) -> dict[str, Any]:
    """The env arguments of a training run's settings (reward weight, history, split)."""
    kw: dict[str, Any] = {} if settings.get("wear_weight") is None else {"wear_weight": settings["wear_weight"]}
    for key in ("history", "split"):
        if settings.get(key) is not None:
            kw[key] = settings[key]
    return kw


def validation_vec_env(settings: dict, landings: int = VALIDATION_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR):
    """The validation set as one SB3 ``VecEnv`` (sub-env i flies validation landing i) in the
    training settings' env version, split, reward and observation, on the batched adapter (every
    action mode, the monitor's health observation); normalized (frozen statistics) when training
    normalizes. Call :func:`reset_validation` before each pass."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    n = len(validation_set(landings, wear))
    env = settings.get("env", "v0")
    kw = env_kwargs(settings)
    health = bool(settings.get("health_obs"))
    from .sb3_vec import BrakeSB3VecEnv

    venv = BrakeSB3VecEnv(n, version=int(env[1:]), action_mode=settings["action_mode"], health_obs=health, **kw)
    venv = VecMonitor(venv)
    if settings.get("normalize"):
        venv = VecNormalize(venv, training=False, norm_reward=False)
    return venv


def reset_validation(venv, landings: int = VALIDATION_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR):
    """Seed and install the brakes of the validation set on ``venv`` (one sub-env per landing),
    then reset it; returns the first observations."""
    vset = validation_set(landings, wear)
    if venv.num_envs != len(vset):
        raise ValueError(f"the validation env has {venv.num_envs} sub-envs for {len(vset)} validation landings")
    from stable_baselines3.common.vec_env import VecEnvWrapper

    base = venv
    while isinstance(base, VecEnvWrapper):  # VecNormalize / VecMonitor: the seeds live on the innermost VecEnv
        base = base.venv
    base._seeds = [s for s, _ in vset]  # SB3's per-sub-env reset seeds (VecEnv.seed sets s + i)
    base.set_options([{"wear_fraction": w} for _, w in vset])
    return venv.reset()


def fly(
    predict: Callable[[np.ndarray, Any, np.ndarray], tuple[np.ndarray, Any]],
    venv,
    landings: int = VALIDATION_LANDINGS,
    wear: Sequence[float] = VALIDATION_WEAR,
) -> list[dict]:
    """Fly the validation set on ``venv`` with ``predict(obs, state, episode_start) -> (actions,
    state)`` (SB3's ``model.predict`` signature, deterministic); returns each landing's summary
    (its ``return`` is the env's own, never a normalized reward). Later (autoreset) landings of a
    sub-env are ignored."""
    obs = reset_validation(venv, landings, wear)
    n = venv.num_envs
    done = np.zeros(n, bool)
    lands: list[dict | None] = [None] * n
    state, start = None, np.ones(n, bool)
    while not done.all():
        act, state = predict(obs, state, start)
        obs, _, d, infos = venv.step(act)
        start = d
        for i in np.flatnonzero(d & ~done):
            lands[i] = infos[i]["landing"]
        done |= d
    return lands  # type: ignore[return-value]


def score(lands: list[dict], wear: Sequence[float] = VALIDATION_WEAR) -> dict[str, Any]:
    """The validation score (module docstring) of the landings ``fly`` returned."""
    per = len(lands) // len(wear)

    def agg(ls: list[dict]) -> dict[str, Any]:
        stopped = [x for x in ls if x["stopped"]]
        ok = [bool(x["stopped"]) and not bool(x["locked"]) for x in ls]
        return {
            "mean_return": float(np.mean([float(x["return"]) for x in ls])),
            "mean_cost": float(np.mean([float(x.get("cost", np.nan)) for x in ls])),
            "stop_rate": len(stopped) / len(ls),
            "lock_rate": sum(bool(x["locked"]) for x in ls) / len(ls),
            "usable_rate": float(np.mean(ok)),
            "usable": bool(all(ok)),
            "stopping_distance_m": float(np.mean([x["stopping_distance_m"] for x in stopped])) if stopped else np.nan,
        }

    out = agg(lands)
    out["by_wear"] = {str(float(w)): agg(lands[k * per : (k + 1) * per]) for k, w in enumerate(wear)}
    return out


def rank(res: dict[str, Any]) -> tuple[float, float]:
    """The model-selection key of a validation score: (usable_rate, mean_return), higher is better."""
    return (float(res["usable_rate"]), float(res["mean_return"]))


def validate_policy(
    spec, landings: int = VALIDATION_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR
) -> dict[str, Any]:
    """The validation score of a policy (a spec string :func:`train.common.load_policy` takes, or a
    loaded :class:`train.common.Policy`): batched where the policy predicts in batches, one landing
    at a time otherwise."""
    from .common import Policy, load_policy

    pol = spec if isinstance(spec, Policy) else load_policy(spec)
    vset = validation_set(landings, wear)
    if pol.act_batch is not None:
        settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
        venv = validation_vec_env(settings, landings, wear)
        try:
            lands = fly(lambda o, s, start: (pol.act_batch(o, start), None), venv, landings, wear)
        finally:
            venv.close()
        return score(lands, wear)
    env = pol.make_env()
    lands = []
    try:
        for seed, w in vset:
            obs, _ = env.reset(seed=seed, options={"wear_fraction": w})
            pol.reset()
            while True:
                obs, _, te, tr, info = env.step(pol(obs))
                if te or tr:
                    break
            lands.append(info["landing"])
    finally:
        env.close()
    return score(lands, wear)
