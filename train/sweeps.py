"""Ray Tune for the kit: training seeds as Tune trials, and hyperparameter sweeps of ``brake train``.

* :func:`train_seeds` trains the seeds of a ``brake benchmark`` run as the trials of one
  :class:`ray.tune.Tuner` (a grid over the seed). Each trial trains into its own trial folder on
  whichever node runs it and reports the model folder as a Tune checkpoint; the driver copies
  every finished checkpoint to ``OUT/seed<s>/`` (atomically: a temp folder, then a rename). On a
  multi-node cluster Tune's ``storage_path`` must be storage every node reaches (NFS, or a cloud
  URI such as ``s3://bucket/path``, ``--storage``), as Ray requires for checkpoints.
* :func:`sweep` (``brake sweep``) trains one configuration under sampled hyperparameters
  (``--param learning_rate=loguniform:1e-4:1e-3``) and scores each trial on **validation**
  landings (:mod:`train.validation`): drawn from the training split's randomized distribution
  with seeds 200000 + i, each on a new, a mid-life and a worn brake, disjoint from the training
  seeds and from the benchmark's evaluation seeds, never the 32 test scenarios (selecting on the
  test split would make the benchmark's numbers optimistic). The trial configurations are drawn
  from ``numpy.random.default_rng(seed)`` before Tune starts, so a sweep is reproducible and
  resumable: every finished trial is appended to ``OUT/trials.jsonl`` and a rerun into the same
  folder runs only the missing ones. Outputs: ``trials.jsonl``, ``sweep.json``, ``sweep.csv``
  and ``sweep.md`` (trials ranked by the metric).

Needs the ``[ray]`` extra (``pip install "aircraft-brake-gym[ray]"``).
"""

from __future__ import annotations

import json
import math
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli
from brake_env.files import Field, JsonLinesLog, atomic_write_text, write_json

from .backends import ray_init
from .validation import VALIDATION_SEED_BASE, VALIDATION_WEAR  # noqa: F401  (VALIDATION_SEED_BASE: brake sweep's seeds)

METRICS = ("val_return", "val_stop_rate", "val_lock_rate", "val_usable_rate")
TUNABLE_FIELDS = ("n_envs", "gamma")
"""Configuration fields a sweep may set besides the algorithm's hyperparameters."""


# ---- validation --------------------------------------------------------------------------------


def validation_landings(policy, env, seeds) -> Iterator[tuple[int, dict]]:
    """Fly ``policy`` (``obs -> action`` with ``reset()``) one landing per reset seed of ``seeds`` on
    ``env`` (a new brake each); yields ``(seed, the landing's summary)``."""
    from .flights import Flight, fly_each

    for f, land in fly_each(env, policy, (Flight(s) for s in seeds)):
        yield f.seed, land


def validate(spec: str, landings: int = 32) -> dict[str, float]:
    """The policy ``spec`` on the validation set (:mod:`train.validation`: ``landings`` reset seeds
    200000 + j from the training distribution, each on a new, a mid-life and a worn brake): mean
    return, stop, lock and usable rates."""
    from .validation import validate_policy

    res = validate_policy(spec, landings)
    return {
        "val_return": float(res["mean_return"]),
        "val_stop_rate": float(res["stop_rate"]),
        "val_lock_rate": float(res["lock_rate"]),
        "val_usable_rate": float(res["usable_rate"]),
    }


# ---- search space ------------------------------------------------------------------------------


def parse_param(text: str) -> tuple[str, tuple]:
    """``NAME=loguniform:LOW:HIGH``, ``NAME=uniform:LOW:HIGH``, ``NAME=int:LOW:HIGH`` (inclusive) or
    ``NAME=choice:A,B,...`` -> (name, (kind, ...)); ``ValueError`` with the accepted forms."""
    forms = "NAME=loguniform:LOW:HIGH, NAME=uniform:LOW:HIGH, NAME=int:LOW:HIGH or NAME=choice:A,B,..."
    name, sep, rest = text.partition("=")
    kind, _, args = rest.partition(":")
    name = name.strip()
    if not sep or not name.isidentifier() or not args:
        raise ValueError(f"bad --param {text!r}: expected {forms}")
    if kind == "choice":
        values = [_literal(v) for v in args.split(",") if v.strip()]
        if not values:
            raise ValueError(f"bad --param {text!r}: choice needs at least one value")
        return name, ("choice", tuple(values))
    if kind in ("loguniform", "uniform", "int"):
        try:
            lo, hi = (float(v) for v in args.split(":"))
        except ValueError:
            raise ValueError(f"bad --param {text!r}: {kind} needs LOW:HIGH numbers") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi) or (kind == "loguniform" and lo <= 0):
            raise ValueError(f"bad --param {text!r}: need finite LOW < HIGH (and LOW > 0 for loguniform)")
        if kind == "int" and (lo != int(lo) or hi != int(hi)):
            raise ValueError(f"bad --param {text!r}: int needs integer bounds")
        return name, (kind, lo, hi)
    raise ValueError(f"bad --param {text!r}: unknown distribution {kind!r}; expected {forms}")


def _literal(v: str):
    v = v.strip()
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(v.lower(), v)


def sample_trials(space: dict[str, tuple], samples: int, seed: int) -> list[dict[str, Any]]:
    """``samples`` hyperparameter sets drawn from ``space`` with ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    trials = []
    for _ in range(samples):
        t: dict[str, Any] = {}
        for name, d in space.items():
            if d[0] == "choice":
                t[name] = d[1][int(rng.integers(len(d[1])))]
            elif d[0] == "uniform":
                t[name] = float(rng.uniform(d[1], d[2]))
            elif d[0] == "loguniform":
                t[name] = float(math.exp(rng.uniform(math.log(d[1]), math.log(d[2]))))
            else:
                t[name] = int(rng.integers(int(d[1]), int(d[2]) + 1))
        trials.append(t)
    return trials


# ---- training one trial ------------------------------------------------------------------------


def train_trial(
    cfg_path: str,
    seed: int,
    out: str,
    timesteps: int | None,
    overrides: dict | None = None,
    eval_every: int = 0,
    edge_check: bool = False,
) -> str:
    """Train one seed of a configuration with ``overrides`` (hyperparameters, ``n_envs``, ``gamma``),
    validated every ``eval_every`` steps (0: never; :mod:`train.validation`); ``edge_check``: as
    :func:`train.training.train_config`."""
    from .training import train_config

    return train_config(cfg_path, seed, out, timesteps, overrides, eval_every, edge_check=edge_check)


def _copy_model_dir(src: Path, dest: Path) -> None:
    """Copy a trained model folder to ``dest`` atomically (a sibling temp folder, then a rename)."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}-", dir=dest.parent))
    try:
        shutil.copytree(src, tmp, dirs_exist_ok=True)
        if dest.exists():
            shutil.rmtree(dest)
        tmp.rename(dest)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def _tuner(trainable, param_space: dict, name: str, storage: str | None, workers: int, out: Path, callbacks=None):
    from ray import tune

    storage_path = storage or str((out / "ray_results").resolve())
    return tune.Tuner(
        tune.with_resources(trainable, {"cpu": 1}),
        param_space=param_space,
        tune_config=tune.TuneConfig(max_concurrent_trials=max(1, workers)),
        run_config=tune.RunConfig(name=name, storage_path=storage_path, verbose=0, callbacks=callbacks),
    )


def _seed_trainable(config: dict) -> None:
    from ray import tune

    work = Path(tempfile.mkdtemp(prefix=f"seed{config['seed']}-"))
    try:
        train_trial(config["cfg_path"], config["seed"], str(work / "model"), config["timesteps"], None,
                    config.get("eval_every", 0), config.get("edge_check", False))  # fmt: skip
        ckpt = tune.Checkpoint.from_directory(str(work / "model"))
        tune.report({"seed": config["seed"], "done": 1}, checkpoint=ckpt)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def train_seeds(
    cfg_path: str,
    seeds: list[int],
    out: Path,
    timesteps: int | None,
    workers: int = 2,
    address: str | None = None,
    storage: str | None = None,
    eval_every: int = 0,
) -> None:
    """Train ``seeds`` of the configuration as Tune trials; each model lands in ``out/seed<s>/``."""
    ray_init(address, workers if address is None else None)
    from ray import tune

    space = {"cfg_path": cfg_path, "timesteps": timesteps, "eval_every": eval_every, "edge_check": True}
    space["seed"] = tune.grid_search(list(seeds))
    results = _tuner(_seed_trainable, space, "train-seeds", storage, workers, out).fit()
    errors = [str(r.error) for r in results if r.error is not None]
    if errors:
        raise RuntimeError(f"training trials failed: {errors}")
    for r in results:
        with r.checkpoint.as_directory() as d:
            _copy_model_dir(Path(d), out / f"seed{r.config['seed']}")


def _sweep_trainable(config: dict) -> None:
    from ray import tune

    i = config["trial"]
    work = Path(tempfile.mkdtemp(prefix=f"trial{i}-"))
    try:
        t0 = time.perf_counter()
        params = config["trials"][i]
        model = train_trial(config["cfg_path"], config["seed"], str(work / "model"), config["timesteps"], params)
        scores = validate(model, config["landings"])
        tune.report(
            {"trial": i, **scores, "train_s": time.perf_counter() - t0},
            checkpoint=tune.Checkpoint.from_directory(str(work / "model")),
        )
    finally:
        shutil.rmtree(work, ignore_errors=True)


def sweep(
    agent: str,
    space: dict[str, tuple],
    samples: int,
    out: Path,
    timesteps: int | None = None,
    seed: int = 0,
    metric: str = "val_return",
    landings: int = 32,
    workers: int = 2,
    address: str | None = None,
    storage: str | None = None,
    keep_models: bool = True,
    log=print,
    overwrite: bool = False,
) -> dict[str, Any]:
    """The sweep of the module docstring; returns (and writes) the ranked trials. ``out/trials.jsonl``
    of another sweep raises ``ValueError`` unless ``overwrite``; another process writing it too."""
    from .agent_config import load_config

    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    if not space:
        raise ValueError("a sweep needs at least one --param")
    cfg = load_config(agent)
    bad = [k for k in space if k not in TUNABLE_FIELDS and k in ("policy", "env_wrapper", "normalize")]
    if bad:
        raise ValueError(f"cannot sweep {bad}: they define the agent, not its hyperparameters")
    sampled = sample_trials(space, samples, seed)
    out.mkdir(parents=True, exist_ok=True)
    jl = JsonLinesLog(out / "trials.jsonl")
    header = json.loads(json.dumps({"kind": "brake-sweep", "agent": cfg.name, "config": cfg.path, "seed": seed,
                                    "timesteps": timesteps or cfg.timesteps, "landings": landings,
                                    "validation_wear": list(VALIDATION_WEAR),
                                    "space": {k: list(v) for k, v in space.items()}}))  # fmt: skip
    with jl.lock():
        try:
            return _sweep(jl, header, cfg, sampled, samples, out, timesteps, seed, metric, landings, workers,
                          address, storage, keep_models, log, overwrite)  # fmt: skip
        except KeyboardInterrupt:
            kept = len(jl.read()[1]) if jl.read()[0] == header else 0
            raise cli.Interrupted(f"{kept}/{samples} trials saved in {jl.path}; sweep.json not written") from None


TRIAL_SCHEMA = {
    "trial": Field("int", low=0),
    "params": Field("dict"),
    "val_return": Field("number"),
    "val_stop_rate": Field("number", low=0, high=1),
    "val_lock_rate": Field("number", low=0, high=1),
    "val_usable_rate": Field("number", low=0, high=1),
    "train_s": Field("number", low=0),
}
"""The schema of a line of ``trials.jsonl``."""


def _sweep(jl, header, cfg, sampled, samples, out, timesteps, seed, metric, landings, workers, address, storage,
           keep_models, log, overwrite) -> dict[str, Any]:  # fmt: skip
    old, rows = jl.read(TRIAL_SCHEMA, key=lambda r: r["trial"])
    if old != header and (old is not None or rows) and not overwrite:
        raise ValueError(
            f"{jl.path} holds the trials of another sweep ({old}): pass --overwrite to replace it, "
            "or give another --out"
        )
    if old != header or overwrite:
        jl.start(header)
        rows = []
    done = {int(r["trial"]): r for r in rows}
    todo = [i for i in range(samples) if i not in done]
    t0 = time.perf_counter()
    if todo:
        log(f"brake sweep: {len(todo)} trial(s) of {cfg.name} on Ray ({address or 'local'}, {workers} at a time)")
        ray_init(address, workers if address is None else None)
        from ray import tune

        class _Save(tune.Callback):  # each finished trial reaches trials.jsonl at once (resume)
            def on_trial_result(self, iteration, trials, trial, result, **info):  # noqa: ARG002
                i = int(result["trial"])
                if i in done:  # (a trial reported again: logged once)
                    return
                row = {"trial": i, "params": sampled[i], **{m: float(result[m]) for m in METRICS},
                       "train_s": float(result["train_s"])}  # fmt: skip
                done[i] = row
                jl.append(row)

        space_t = {"cfg_path": cfg.path, "seed": seed, "timesteps": timesteps, "landings": landings,
                   "trials": sampled, "trial": tune.grid_search(todo)}  # fmt: skip
        results = _tuner(_sweep_trainable, space_t, "sweep", storage, workers, out, [_Save()]).fit()
        errors = [str(r.error) for r in results if r.error is not None]
        if errors:
            raise RuntimeError(f"sweep trials failed: {errors}")
        if keep_models:
            for r in results:
                with r.checkpoint.as_directory() as d:
                    _copy_model_dir(Path(d), out / f"trial{r.config['trial']}")
    ranked = sorted(done.values(), key=lambda r: -r[metric] if metric != "val_lock_rate" else r[metric])
    doc = {**header, "metric": metric, "samples": samples, "trials": ranked, "wall_s": time.perf_counter() - t0}
    write_json(out / "sweep.json", doc)
    flat = [{"trial": r["trial"], **r["params"], **{m: r[m] for m in METRICS}} for r in ranked]
    from .outputs import write_csv

    write_csv(out / "sweep.csv", flat)
    atomic_write_text(out / "sweep.md", sweep_markdown(doc) + "\n")
    return doc


def sweep_markdown(doc: dict) -> str:
    """The trials of a sweep (random or TPE) as a markdown table, in the document's order."""
    names = list(doc["space"])
    cols = [("trial", "trial", "")]
    if any("state" in r for r in doc["trials"]):
        cols += [("state", "state", ""), ("steps", "steps", "")]
    cols += [(n, n, ".4g") for n in names]
    cols += [("val_return", "validation return", ".3f"), ("val_stop_rate", "stop rate", ".3f"),
             ("val_lock_rate", "lock rate", ".3f"), ("val_usable_rate", "usable rate", ".3f")]  # fmt: skip
    rows = [{**r, **r["params"], **{m: r.get(m) for m in METRICS}} for r in doc["trials"]]
    return cli.markdown_table(rows, cols)
