"""Hyperparameter studies with Optuna: TPE sampling, pruning on intermediate validation scores.

``brake sweep --search tpe`` (:func:`study`) tunes one agent configuration in a resumable
Optuna study:

* **Sampler:** ``optuna.samplers.TPESampler(seed=seed)`` over the ``--param`` space
  (``loguniform`` -> ``suggest_float(log=True)``, ``uniform`` -> ``suggest_float``, ``int`` ->
  ``suggest_int``, ``choice`` -> ``suggest_categorical``).
* **Scores:** every trial trains with the periodic validation of :mod:`train.validation`
  (``reports`` evaluations over the trial's steps, never a test scenario); each evaluation is
  reported to Optuna (``trial.report``) and the **pruner** (``median``: ``MedianPruner``,
  ``hyperband``: ``HyperbandPruner``, ``none``) stops a trial whose intermediate score is behind;
  the trial's value is its last validation score.
* **Resumable:** the study lives in ``OUT/study.db`` (SQLite, ``load_if_exists``): a rerun into
  the same folder runs only the trials still missing (a trial cut by Ctrl-C is marked failed and
  run again). The study keeps the sweep's definition (agent, space, budget, seed, metric) and
  refuses another one unless ``overwrite``.
* **Outputs:** ``sweep.json`` (every trial: state, parameters, intermediate and final scores,
  training seconds), ``sweep.csv``, ``sweep.md`` (complete trials ranked, then pruned ones), and
  ``trial<k>/`` (each complete trial's model, unless ``keep_models=False``).

Needs ``optuna`` (the ``[tune]`` extra).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from brake_env import cli
from brake_env.files import atomic_write_text, write_json

from .sweeps import METRICS, TUNABLE_FIELDS, _copy_model_dir

PRUNERS = ("median", "hyperband", "none")
STUDY_NAME = "brake-sweep"

_VAL_KEY = {"val_return": "mean_return", "val_stop_rate": "stop_rate", "val_lock_rate": "lock_rate",
            "val_usable_rate": "usable_rate"}  # fmt: skip


def _import_optuna():
    try:
        import optuna
    except ImportError:
        raise ValueError('brake sweep --search tpe needs Optuna: pip install "aircraft-brake-gym[tune]"') from None
    return optuna


def _pruner(optuna, name: str):
    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=2, n_warmup_steps=0)
    if name == "hyperband":
        return optuna.pruners.HyperbandPruner(min_resource=1)
    if name == "none":
        return optuna.pruners.NopPruner()
    raise ValueError(f"pruner must be one of {PRUNERS}, got {name!r}")


def _suggest(trial, space: dict[str, tuple]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name, d in space.items():
        if d[0] == "choice":
            out[name] = trial.suggest_categorical(name, list(d[1]))
        elif d[0] == "loguniform":
            out[name] = trial.suggest_float(name, d[1], d[2], log=True)
        elif d[0] == "uniform":
            out[name] = trial.suggest_float(name, d[1], d[2])
        else:
            out[name] = trial.suggest_int(name, int(d[1]), int(d[2]))
    return out


def study(
    agent: str,
    space: dict[str, tuple],
    samples: int,
    out: Path,
    timesteps: int | None = None,
    seed: int = 0,
    metric: str = "val_return",
    landings: int = 32,
    reports: int = 4,
    pruner: str = "median",
    keep_models: bool = True,
    log=print,
    overwrite: bool = False,
) -> dict[str, Any]:
    """The study of the module docstring; returns (and writes) its trials."""
    from .agent_config import load_config

    optuna = _import_optuna()
    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    if not space:
        raise ValueError("a sweep needs at least one --param")
    if not (isinstance(reports, int) and reports >= 1):
        raise ValueError(f"reports must be an integer >= 1, got {reports!r}")
    _pruner(optuna, pruner)  # validates the name
    cfg = load_config(agent)
    bad = [k for k in space if k not in TUNABLE_FIELDS and k in ("policy", "env_wrapper", "normalize")]
    if bad:
        raise ValueError(f"cannot sweep {bad}: they define the agent, not its hyperparameters")
    budget = int(timesteps or cfg.timesteps)
    every = max(1, budget // reports)
    header = json.loads(json.dumps({
        "kind": "brake-sweep", "search": "tpe", "pruner": pruner, "agent": cfg.name, "config": cfg.path,
        "seed": seed, "timesteps": budget, "landings": landings, "reports": reports, "metric": metric,
        "space": {k: list(v) for k, v in space.items()},
    }))  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    db = out / "study.db"
    direction = "minimize" if metric == "val_lock_rate" else "maximize"
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{db.resolve()}"
    if db.exists():
        try:
            old = optuna.load_study(study_name=STUDY_NAME, storage=storage).user_attrs.get("header")
        except Exception as exc:  # noqa: BLE001 (not a study of this kit: a clear message)
            if not overwrite:
                msg = f"{db} is not a brake sweep study ({exc}): pass --overwrite or another --out"
                raise ValueError(msg) from None
            old = None
        if old != header:
            if not overwrite:
                raise ValueError(
                    f"{db} holds another sweep ({old}): pass --overwrite to replace it, or give another --out"
                )
            db.unlink()
    st = optuna.create_study(
        study_name=STUDY_NAME,
        storage=storage,
        direction=direction,
        sampler=optuna.samplers.TPESampler(seed=seed),
        pruner=_pruner(optuna, pruner),
        load_if_exists=True,
    )
    st.set_user_attr("header", header)
    finished = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    key = _VAL_KEY[metric]

    def objective(trial) -> float:
        from .training import train_config

        params = _suggest(trial, space)
        work = Path(tempfile.mkdtemp(prefix=f"trial{trial.number}-", dir=out))
        t0 = time.perf_counter()
        last: dict[str, Any] = {}

        def on_validation(res: dict) -> bool:
            last.clear()
            last.update(res)
            step = int(res["timesteps"])
            trial.report(float(res[key]), step)
            trial.set_user_attr(f"val@{step}", {m: float(res[_VAL_KEY[m]]) for m in METRICS})
            return not trial.should_prune()

        try:
            train_config(cfg.path, seed, str(work / "model"), budget, params, every, landings, on_validation)
            trial.set_user_attr("train_s", time.perf_counter() - t0)
            if trial.should_prune() and last and int(last["timesteps"]) < budget:
                raise optuna.TrialPruned(f"validation {metric} {last[key]:.4g} at {last['timesteps']} steps")
            if not last or int(last["timesteps"]) < budget:  # no evaluation at the end of the budget
                from .validation import validate_policy

                last = {**validate_policy(str(work / "model" / "model.zip"), landings), "timesteps": budget}
                trial.set_user_attr(f"val@{budget}", {m: float(last[_VAL_KEY[m]]) for m in METRICS})
            if keep_models:
                _copy_model_dir(work / "model", out / f"trial{trial.number}")
            return float(last[key])
        finally:
            shutil.rmtree(work, ignore_errors=True)

    def missing() -> int:
        return samples - sum(t.state in finished for t in st.get_trials(deepcopy=False))

    t0 = time.perf_counter()
    if missing() > 0:
        log(f"brake sweep: {missing()} trial(s) of {cfg.name}, TPE + {pruner} pruner, {reports} validations each")
    try:
        while missing() > 0:
            st.optimize(objective, n_trials=1, catch=())
    except KeyboardInterrupt:
        done = samples - missing()
        raise cli.Interrupted(f"{done}/{samples} trials saved in {db}; sweep.json not written") from None
    doc = {**header, "samples": samples, "trials": _trials(st, optuna, metric), "wall_s": time.perf_counter() - t0}
    write_json(out / "sweep.json", doc)
    from .outputs import write_csv
    from .sweeps import sweep_markdown

    flat = [{"trial": r["trial"], "state": r["state"], **r["params"], **{m: r.get(m) for m in METRICS}}
            for r in doc["trials"]]  # fmt: skip
    write_csv(out / "sweep.csv", flat)
    atomic_write_text(out / "sweep.md", sweep_markdown(doc) + "\n")
    return doc


def _trials(st, optuna, metric: str) -> list[dict[str, Any]]:
    """The finished trials: complete ones ranked by the metric, then pruned ones."""
    rows = []
    for t in st.get_trials(deepcopy=False):
        if t.state not in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED):
            continue
        vals = {int(k[4:]): v for k, v in t.user_attrs.items() if k.startswith("val@")}
        last = vals[max(vals)] if vals else {}
        rows.append({
            "trial": t.number, "state": t.state.name.lower(), "params": dict(t.params),
            **{m: last.get(m) for m in METRICS}, "steps": max(vals) if vals else 0,
            "intermediate": {str(k): vals[k] for k in sorted(vals)}, "train_s": t.user_attrs.get("train_s"),
        })  # fmt: skip
    sign = 1.0 if metric == "val_lock_rate" else -1.0
    return sorted(rows, key=lambda r: (r["state"] != "complete", sign * (r[metric] if r[metric] is not None else 0)))
