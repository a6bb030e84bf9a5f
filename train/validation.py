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
    """The env arguments of a training run's settings (reward weight, history, split)."""
    kw: dict[str, Any] = {} if settings.get("wear_weight") is None else {"wear_weight": settings["wear_weight"]}
    for key in ("history", "split", "wear_pricing"):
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


def _fly_reset(predict, venv, obs) -> list[dict]:
    """Fly every sub-env of ``venv`` (reset: first observations ``obs``) to the end of its first landing."""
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
        for (seed, _), opt in zip(vset, _options(env.unwrapped.split, landings, wear), strict=True):
            obs, _ = env.reset(seed=seed, options=opt)
            pol.reset()
            while True:
                obs, _, te, tr, info = env.step(pol(obs))
                if te or tr:
                    break
            lands.append(info["landing"])
    finally:
        env.close()
    return score(lands, wear)


EDGE_SEED_BASE = 300_000
"""Reset seed of edge-check landing j: 300000 + j (neither a validation nor a test seed)."""

EDGE_LANDINGS = 16
"""Edge-check aircraft (reset seeds) by default: 2 x 16 landings per wear state, 96 in all."""


def edge_scenarios(split, landings: int = EDGE_LANDINGS) -> tuple | None:
    """The edge check's scenarios: the split's lowest-friction training family (ice on ``v1``),
    landing j (j < ``landings``) drawn within it from ``numpy.random.default_rng(300000 + j)``,
    landing ``landings + j`` the same aircraft on that family's own Burckhardt set, the training
    distribution's low-friction edge (the lowest family is interpolated towards a higher-friction
    neighbour); None for a split that trains on fixed scenarios. Never a test scenario: the
    aircraft (mass, touchdown speed) are drawn."""
    import dataclasses

    from brake_env.params import RUNWAYS
    from brake_env.splits import FRICTION_ORDER, get_split

    validation_set(landings)  # (checks landings)
    dist = get_split(split).train_distribution()
    if dist is None:
        return None
    family = [f for f in FRICTION_ORDER if f in dist.families][-1]
    own = next(r for r in RUNWAYS if r.name == family)
    drawn = [dist.draw(np.random.default_rng(EDGE_SEED_BASE + j), family=family) for j in range(int(landings))]
    return (*drawn, *(dataclasses.replace(sc, runway=own) for sc in drawn))


def edge_check(spec, landings: int = EDGE_LANDINGS, wear: Sequence[float] = VALIDATION_WEAR) -> dict[str, Any] | None:
    """The validation score (:func:`score`) of a batched policy (an SB3 model path, or a loaded
    :class:`train.common.Policy`) on the edge check's 2 x ``landings`` landings
    (:func:`edge_scenarios`) at each wear; None for a split without a training distribution.

    The validation set holds 4 landings of each family per wear, at random positions of its
    friction range: too few near the edge to see a lock rate of a few per cent there, which is
    where the direct-current policies of the kit's study locked (docs/benchmark.md)."""
    from pathlib import Path

    from stable_baselines3.common.vec_env import VecEnvWrapper

    from .common import Policy, load_policy, read_model_meta

    pol = spec if isinstance(spec, Policy) else load_policy(str(spec))
    if pol.act_batch is None:
        raise ValueError(f"the edge check needs a batched policy (an SB3 model), got {pol.name!r}")
    meta = None if isinstance(spec, Policy) else read_model_meta(Path(str(spec)))
    split = (meta or {}).get("split") or ("v1" if pol.env == "v1" else "paper32")
    scen = edge_scenarios(split, landings)
    if scen is None:
        return None
    n = len(scen)
    settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
    venv = validation_vec_env(settings, n, wear)
    try:
        base = venv
        while isinstance(base, VecEnvWrapper):
            base = base.venv
        base._seeds = [EDGE_SEED_BASE + j % int(landings) for _ in wear for j in range(n)]
        base.set_options([{"wear_fraction": float(w), "scenario": scen[j]} for w in wear for j in range(n)])
        lands = _fly_reset(lambda o, st, start: (pol.act_batch(o, start), None), venv, venv.reset())
    finally:
        venv.close()
    return score(lands, wear)


def _edge_summary(res: dict[str, Any] | None) -> dict[str, Any] | None:
    return None if res is None else {k: res[k] for k in ("usable_rate", "lock_rate", "stop_rate", "mean_return")}


def confirm_best(out, landings: int = EDGE_LANDINGS) -> dict[str, Any] | None:
    """Confirm a validated training's ``best/`` against its final model on the edge check
    (:func:`edge_check`): where the final model was usable on its training's last validation pass
    and more of its edge-check landings are usable (stopped, no lock) than of ``best/``'s, it
    becomes ``best/`` (files replaced atomically). The result (both scores and the choice) is
    recorded as ``edge_check`` in ``out/model.json`` and ``out/best/model.json``; returns it, or
    None where there is nothing to compare (no ``best/``, no edge set). A benchmark's trainings do
    this (:func:`train.training.train_config` with ``edge_check``)."""
    import json
    import shutil
    import tempfile
    from pathlib import Path

    from brake_env.files import write_json

    out = Path(out)
    best, final = out / "best" / "model.zip", out / "model.zip"
    if not (best.is_file() and final.is_file()):
        return None
    meta_f = json.loads((out / "model.json").read_text())
    meta_b = json.loads((out / "best" / "model.json").read_text())
    hist = meta_f.get("eval_history") or []
    final_usable = bool(hist) and bool(hist[-1]["usable"])
    score_b = edge_check(str(best), landings)
    if score_b is None:
        return None
    score_f = edge_check(str(final), landings) if final_usable else None
    chosen = "final" if score_f is not None and score_f["usable_rate"] > score_b["usable_rate"] else "best"
    rec = {
        "landings": 2 * int(landings) * len(VALIDATION_WEAR),
        "seed_base": EDGE_SEED_BASE,
        "best": {"timesteps": meta_b.get("num_timesteps"), **_edge_summary(score_b)},
        "final": None if score_f is None else {"timesteps": meta_f.get("num_timesteps"), **_edge_summary(score_f)},
        "final_usable_on_validation": final_usable,
        "chosen": chosen,
    }
    if chosen == "final":
        tmp = Path(tempfile.mkdtemp(prefix=".best-", dir=out))
        try:
            for name in ("model.zip", "vecnormalize.pkl"):
                if (out / name).is_file():
                    shutil.copy2(out / name, tmp / name)
            write_json(tmp / "model.json", {**meta_f, "status": "best", "validation": hist[-1], "edge_check": rec})
            old = out / ".best-replaced"
            if old.exists():
                shutil.rmtree(old)
            (out / "best").rename(old)  # (two renames: a best/ is always there, or its replacement beside it)
            tmp.rename(out / "best")
            shutil.rmtree(old, ignore_errors=True)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
    else:
        write_json(out / "best" / "model.json", {**meta_b, "edge_check": rec})
    write_json(out / "model.json", {**meta_f, "edge_check": rec})
    return rec
