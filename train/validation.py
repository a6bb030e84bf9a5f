"""The validation set: what training, model selection and tuning score on, never the test split.

The benchmark's 32 test scenarios are flown only by ``brake eval`` and ``brake benchmark`` at the
end. Everything that *chooses* (the periodic evaluation during ``brake train`` and its ``best/``
model, the time to a usable anti-skid, every ``brake sweep`` trial) flies the **validation
landings** instead:

* landing ``j`` (``j = 0 .. landings - 1``) is reset with seed ``200000 + j``
  (:data:`VALIDATION_SEED_BASE`; training seeds are small, the benchmark's test seeds are
  100000 + 100 s + e) on a scenario of the split's **training** distribution (on ``v1``:
  randomized mass and runway friction, never one of the 32 test scenarios), **stratified by
  runway family** as the test set is (:func:`validation_scenarios`: landing j is of family
  j mod F in friction order, drawn within it from the generator of seed 200000 + j), so that
  every family weighs the same in the score: the training distribution gives each family the
  same share of *steps*, which makes long ice landings rare *per landing* (32 seed draws held
  no ice landing at all); a split without a randomized distribution (v0's ``paper32``) draws
  the scenario from the reset seed;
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


def validation_scenarios(split, landings: int = VALIDATION_LANDINGS) -> tuple | None:
    """The scenario of every validation landing of ``split`` (a name or a
    :class:`~brake_env.splits.ScenarioSplit`): landing j is of the randomized training
    distribution's family j mod F (families in friction order), drawn within that family from
    ``numpy.random.default_rng(200000 + j)``; None for a split that trains on fixed scenarios
    (``paper32``: the reset seed draws them)."""
    from brake_env.splits import FRICTION_ORDER, get_split

    validation_set(landings)  # (checks landings)
    dist = get_split(split).train_distribution()
    if dist is None:
        return None
    fams = [f for f in FRICTION_ORDER if f in dist.families]
    rngs = (np.random.default_rng(VALIDATION_SEED_BASE + j) for j in range(int(landings)))
    return tuple(dist.draw(r, family=fams[j % len(fams)]) for j, r in enumerate(rngs))


def _options(split, landings: int, wear: Sequence[float]) -> list[dict[str, Any]]:
    """The reset options of every validation landing (wear-major, as :func:`validation_set`)."""
    vset = validation_set(landings, wear)
    scen = None if split is None else validation_scenarios(split, landings)
    out = []
    for k, (_, w) in enumerate(vset):
        opt: dict[str, Any] = {"wear_fraction": w}
        if scen is not None:
            opt["scenario"] = scen[k % int(landings)]
        out.append(opt)
    return out


def env_kwargs(settings: dict) -> dict[str, Any]:
    """The env arguments of a training run's settings (reward options, history, split, the current's
    rise-rate limit)."""
    kw: dict[str, Any] = {} if settings.get("wear_weight") is None else {"wear_weight": settings["wear_weight"]}
    for key in ("history", "split", "wear_pricing", "current_rise_rate", "lock_penalty_per_speed"):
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
    base.set_options(_options(base.venv.envs[0].split, landings, wear))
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
    return _fly_reset(predict, venv, reset_validation(venv, landings, wear))


def model_predictor(model) -> Callable:
    """An SB3 model's deterministic ``predict(obs, state, start)`` for a validation pass (the
    observations already normalized): ``model.predict``, or for a Gaussian MLP actor-critic
    (PPO, A2C) its mean action by the same ATen operations without ``predict``'s module walk and
    distribution objects (:func:`train.policies.sb3.checked_mean`), used once it gave ``predict``'s
    actions, bit for bit, on the pass's first batch (else ``predict`` for the whole pass)."""
    from .policies.sb3 import checked_mean

    mean = checked_mean(model)

    def predict(obs, state, start):
        a = None if mean is None else mean(obs)
        if a is not None:
            return a, None
        return model.predict(obs, state=state, episode_start=start, deterministic=True)

    return predict


def batch_predict(pol) -> Callable:
    """The validation flights' ``predict(obs, state, start)`` of a loaded batched
    :class:`train.policies.Policy`."""

    def predict(o, st, start):
        return pol.act_batch(o, start), None

    return predict


def _fly_reset(predict, venv, obs, park: bool = True) -> list[dict]:
    """Fly every sub-env of ``venv`` (reset: first observations ``obs``) to the end of its first landing.

    A sub-env whose landing ended is parked (``AircraftBrakeVectorEnv.park``: not stepped again
    until the next reset) where ``venv`` is the kit's batched adapter: the long ice landings no
    longer drag the finished ones' physics and monitors along (the landings are the same, bit for
    bit). ``predict`` still sees every row: a network's action for one row can differ in the last
    bit with the number of rows in the batch (1.5e-7 between 1 and 288 rows, measured), and the
    flights must not depend on which landings are still flying. ``park=False``: the loop before
    (every sub-env stepped to the end; ``brake speed --only validation``'s reference)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    from .sb3_vec import BrakeSB3VecEnv

    n = venv.num_envs
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    park_sub = base.venv.park if park and isinstance(base, BrakeSB3VecEnv) else None
    done = np.zeros(n, bool)
    lands: list[dict | None] = [None] * n
    state, start = None, np.ones(n, bool)
    while not done.all():
        act, state = predict(obs, state, start)
        obs, _, d, infos = venv.step(act)
        start = d
        for i in np.flatnonzero(d & ~done):
            lands[i] = infos[i]["landing"]
            if park_sub is not None:
                park_sub(int(i))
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
    """The validation score of a policy (a spec string :func:`train.policies.load_policy` takes, or a
    loaded :class:`train.policies.Policy`): batched where the policy predicts in batches, one landing
    at a time otherwise."""
    from .policies import Policy, load_policy

    pol = spec if isinstance(spec, Policy) else load_policy(spec)
    vset = validation_set(landings, wear)
    if pol.act_batch is not None:
        settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
        venv = validation_vec_env(settings, landings, wear)
        try:
            lands = fly(batch_predict(pol), venv, landings, wear)
        finally:
            venv.close()
        return score(lands, wear)
    from .flights import Flight, fly_each

    env = pol.make_env()
    try:
        plan = [Flight(seed, opt) for (seed, _), opt in zip(vset, _options(env.unwrapped.split, landings, wear),
                                                            strict=True)]  # fmt: skip
        lands = [land for _, land in fly_each(env, pol, plan)]
    finally:
        env.close()
    return score(lands, wear)


EDGE_SEED_BASE = 300_000
"""Reset seed of edge landing j of family k (k in friction order): 300000 + 100 k + j (neither a
validation nor a test seed)."""

EDGE_LANDINGS = 12
"""Edge aircraft per runway family by default: 8 x 12 landings per wear state, 288 in all."""


def edge_scenarios(split, landings: int = EDGE_LANDINGS) -> tuple | None:
    """The edge set's scenarios: for every runway family of the split's training distribution (in
    friction order, k = 0, 1, ...), ``landings`` aircraft drawn within the family from
    ``numpy.random.default_rng(300000 + 100 k + j)``, each on the family's **own** Burckhardt set:
    the end of the family's friction interval (u = 0) that the draws reach only at random (the
    training runways are interpolated from the own set towards a neighbour's; for ice, the lowest
    family, the own set is the low-friction end). None for a split that trains on fixed scenarios.
    Never a test scenario: the aircraft (mass, touchdown speed) are drawn."""
    import dataclasses

    from brake_env.params import RUNWAYS
    from brake_env.splits import FRICTION_ORDER, get_split

    validation_set(landings)  # (checks landings)
    if landings > 100:
        raise ValueError(f"edge landings per family must be at most 100, got {landings}")
    dist = get_split(split).train_distribution()
    if dist is None:
        return None
    out = []
    for k, family in enumerate(FRICTION_ORDER):
        if family not in dist.families:
            continue
        own = next(r for r in RUNWAYS if r.name == family)
        for j in range(int(landings)):
            sc = dist.draw(np.random.default_rng(EDGE_SEED_BASE + 100 * k + j), family=family)
            out.append(dataclasses.replace(sc, runway=own))
    return tuple(out)


def edge_seeds(split, landings: int = EDGE_LANDINGS) -> list[int]:
    """The reset seeds of :func:`edge_scenarios`' landings (the seeds they were drawn from)."""
    from brake_env.splits import FRICTION_ORDER, get_split

    dist = get_split(split).train_distribution()
    fams = [k for k, f in enumerate(FRICTION_ORDER) if dist is not None and f in dist.families]
    return [EDGE_SEED_BASE + 100 * k + j for k in fams for j in range(int(landings))]


def edge_vec_env(settings: dict, landings: int = EDGE_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR):
    """The edge set as one SB3 ``VecEnv`` (as :func:`validation_vec_env`: the training settings'
    env, normalized with frozen statistics when training normalizes), or None for a split
    without a training distribution. Reset it with :func:`reset_edge` before each pass."""
    split = settings.get("split") or ("v1" if settings.get("env") == "v1" else "paper32")
    scen = edge_scenarios(split, landings)
    return None if scen is None else validation_vec_env(settings, len(scen), wear)


def reset_edge(venv, split, landings: int = EDGE_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR):
    """Seed and install the edge set (each scenario at each wear, wear-major) on ``venv``, then
    reset it; returns the first observations."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    scen, seeds = edge_scenarios(split, landings), edge_seeds(split, landings)
    n = len(scen)
    if venv.num_envs != n * len(wear):
        raise ValueError(f"the edge env has {venv.num_envs} sub-envs for {n * len(wear)} edge landings")
    base = venv
    while isinstance(base, VecEnvWrapper):
        base = base.venv
    base._seeds = [seeds[j] for _ in wear for j in range(n)]
    base.set_options([{"wear_fraction": float(w), "scenario": scen[j]} for w in wear for j in range(n)])
    return venv.reset()


def fly_edge(predict, venv, split, landings: int = EDGE_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR):
    """Fly the edge set on ``venv`` (:func:`edge_vec_env`) with ``predict`` (as :func:`fly`);
    returns each landing's summary, wear-major."""
    return _fly_reset(predict, venv, reset_edge(venv, split, landings, wear))


def edge_summary(lands: list[dict], wear: Sequence[float] = VALIDATION_WEAR) -> dict[str, Any]:
    """What a validation pass records of its edge landings: the usable, lock and stop rates, the
    mean return and the scenario names (at their wear) of the locked or unstopped landings."""
    res = score(lands, wear)
    bad = [f"{x['scenario']}@{wear[i * len(wear) // len(lands)]}"
           for i, x in enumerate(lands) if x["locked"] or not x["stopped"]]  # fmt: skip
    return {**{k: res[k] for k in ("usable_rate", "lock_rate", "stop_rate", "mean_return")}, "landings": len(lands),
            "failed": bad}  # fmt: skip


def edge_check(spec, landings: int = EDGE_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR) -> dict[str, Any] | None:
    """The edge set's :func:`edge_summary` for a batched policy (an SB3 model path, or a loaded
    :class:`train.policies.Policy`); None for a split without a training distribution.

    The validation set holds 4 landings of each family per wear, at random positions of its
    friction range: too few near the ends to see a lock rate of a few per cent there, which is
    where the direct-current policies of the kit's study locked (docs/benchmark.md). With
    ``brake train --edge-check`` (and in every ``brake benchmark`` training) each validation pass
    on which every validation landing is usable also flies this set, and model selection ranks
    by it (:func:`selection_key`)."""
    from pathlib import Path

    from .policies import Policy, load_policy
    from .policies.sb3 import read_model_meta

    pol = spec if isinstance(spec, Policy) else load_policy(str(spec))
    if pol.act_batch is None:
        raise ValueError(f"the edge check needs a batched policy (an SB3 model), got {pol.name!r}")
    meta = None if isinstance(spec, Policy) else read_model_meta(Path(str(spec)))
    split = (meta or {}).get("split") or ("v1" if pol.env == "v1" else "paper32")
    settings = {"action_mode": pol.action_mode, "env": pol.env, "split": split, **pol.env_kwargs, "normalize": False}
    venv = edge_vec_env(settings, landings, wear)
    if venv is None:
        return None
    try:
        lands = fly_edge(batch_predict(pol), venv, split, landings, wear)
    finally:
        venv.close()
    return edge_summary(lands, wear)


def selection_key(res: dict[str, Any]) -> tuple[float, ...]:
    """The model-selection key of a validation pass that may carry an ``edge`` summary:
    ``(usable_rate, edge usable_rate, mean_return)``; the edge set is flown only on passes with
    every validation landing usable, so it orders those and the others keep :func:`rank`'s order
    (edge rate 0). Without the edge set, :func:`rank`."""
    if "edge" not in res:
        return rank(res)
    edge = res["edge"]
    return (float(res["usable_rate"]), 0.0 if edge is None else float(edge["usable_rate"]), float(res["mean_return"]))
