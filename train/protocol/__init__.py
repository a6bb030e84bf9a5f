"""The library of ``brake benchmark``: one agent configuration through the kit's evaluation protocol.

``brake benchmark --agent CONFIG --seeds S --out DIR`` (or ``--agent NAME --models MODELS``: the
policies of seeds trained elsewhere, one per seed, :func:`model_sources`; nothing is trained):

1. **Training seeds.** A learned agent (``CONFIG``: a shipped name such as ``ppo_direct`` or an
   RL Zoo-format YAML file, :mod:`train.agent_config`) is trained S times, seeds 0..S-1, in
   parallel processes (``--workers``), each into ``DIR/seed<s>/``. A seed whose model is
   complete is not trained again (an interrupted benchmark resumes). A classical agent
   (``pid``, ``pid-adaptive``) has nothing to train: its seeds are evaluation seeds.
2. **Evaluation on the test split.** Every seed's policy flies the 32 test scenarios, E times
   each (``--episodes``) with evaluation seeds 100000 + 100 s + e (disjoint from every
   training seed), on a new, a mid-life and a worn brake (``--wear``, default 0,0.5,0.9).
   Records are appended to ``DIR/records.jsonl`` as each seed finishes.
3. **Aggregation across seeds** (rliable): for every metric the interquartile mean (IQM) of the
   per-seed, per-scenario scores with a 95 % stratified bootstrap confidence interval (runs
   resampled within each scenario, 2000 resamples), also as ratios to the PID's per-scenario
   mean (``*_vs_pid``: 1 = as the PID, every scenario weighing the same); the probability of
   improvement over the reference PID (return, and brake + tire life used; 500 resamples:
   rliable's is quadratic in the runs x tasks); a per-runway-family table.
4. **RUL impact**: a whole nominal brake life flown by each seed's policy with the HUMS on
   (``brake life one --policy``): landings to brake replacement, tire replacements, lock
   events, HUMS alarms (all false on a nominal brake), largest RUL-estimate error.

Outputs in DIR: ``benchmark.json`` (everything), ``seeds.csv``, ``families.csv``,
``summary.md`` (the markdown tables, also printed), ``pareto.png`` (stopping distance against
brake + tire life used per landing, per seed, with the PID), ``families.png``, and rliable's
figures of the per-(seed, scenario) return with 95 % stratified bootstrap CIs
(:func:`_rliable_figures`): ``aggregates.png`` (IQM, mean, median, optimality gap),
``profile.png`` (performance profiles with CI bands) and ``improvement.png`` (probability of
improvement over the PID). ``--quick`` is the smoke version CI runs: 2 seeds, 2048 training
steps, 1 episode, a new brake, 3-landing lives.

DIR holds one run: a rerun of the same agent and evaluation settings resumes (more ``--seeds``
add seeds); DIR holding another agent's or another configuration's run (its logs, results or
models) is refused unless ``--overwrite``, which replaces it. The outputs are written after the
work, all of one run (``benchmark.json`` last), and one benchmark at a time writes into DIR
(``records.jsonl.lock``).

The statistics and why they are rliable's: :mod:`train.protocol.stats`.
"""

from __future__ import annotations

import json
import re
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from brake_env.files import Field, JsonLinesLog, read_json_file, write_json
from brake_env.params import SCENARIO_NAMES
from brake_env.splits import FRICTION_ORDER

from ..envs import SIM_OPTIONS
from ..outputs import write_csv, write_figures
from ..policies.sb3 import read_model_meta
from ..training import CHECKPOINT_DIR, train_config
from .models import MODEL_SUFFIXES, SIDECAR_SUFFIXES, _model_ids, _models_dir, check_spaces, model_sources, sha256_file
from .report import (
    RETURN_MAX,
    WEAR_COLUMNS,
    _figures,
    format_ci,
    plot_benchmark,
    summary_markdown,
    wear_rows,
    wear_table,
)
from .stats import (
    METRICS,
    RELATIVE,
    STOPPED_ONLY,
    WEAR_METRICS,
    _metric,
    family_rows,
    iqm_ci,
    probability_of_improvement,
    relative_to,
    score_matrix,
)

CLASSICAL = ("pid", "pid-adaptive")
EVAL_SEED_BASE = 100_000


def eval_seeds(seed: int, episodes: int) -> list[int]:
    """The evaluation seeds of training (or classical) seed ``seed``."""
    return [EVAL_SEED_BASE + 100 * seed + e for e in range(episodes)]


_N0 = Field("number", nullable=True, low=0)
LANDING_SCHEMA = {
    "scenario": Field("str", choices=tuple(SCENARIO_NAMES)),
    "family": Field("str", choices=tuple(FRICTION_ORDER)),
    "wear_fraction": Field("number", low=0, high=1),
    "seed": Field("int", low=0),
    "stopped": Field("bool"),
    "locked": Field("bool"),
    **{k: _N0 for k in ("stopping_distance_m", "stopping_time_s", "time_above_high_slip_s", "life_used_pct",
                        "tire_life_used_pct")},
    "return": Field("number"),
}  # fmt: skip
"""The schema of one evaluated landing (:func:`train.evaluate.evaluate`'s record, with its seed)."""
SEED_SCHEMA = {"seed": Field("int", low=0), "records": Field("list", items=LANDING_SCHEMA)}
"""The schema of a line of ``records.jsonl`` / ``pid_records.jsonl``: one seed's landings."""
LIFE_SCHEMA = {
    "seed": Field("int", low=0),
    "landings": Field("int", low=1),
    "life_landings": Field("int", nullable=True, low=1),
    **{k: Field("int", low=0) for k in ("tire_replacements", "lock_events", "hums_alarms", "false_alarms")},
    "rul_err_max": _N0,
}
"""The schema of a line of ``lifetimes.jsonl``."""
OUTPUTS = ("seeds.csv", "families.csv", "lifetimes.csv", "summary.md", "pareto.png", "families.png", "aggregates.png",
           "profile.png", "improvement.png", "benchmark.json")  # fmt: skip
"""What a run writes into DIR after its work (``benchmark.json`` last: there, the set is complete)."""
LOGS = ("records.jsonl", "pid_records.jsonl", "lifetimes.jsonl")


def _check_seed_line(x: dict[str, Any], header: dict[str, Any] | None) -> str | None:
    pols = (header or {}).get("policies") or {}
    if str(x["seed"]) not in pols:
        return f"seed {x['seed']} is not one of the log's seeds {sorted(pols, key=int)}"
    wear = (header or {}).get("wear")
    for j, r in enumerate(x["records"]):
        if r["seed"] != x["seed"]:
            return f"records[{j}] is of seed {r['seed']}, the line of seed {x['seed']}"
        if wear is not None and r["wear_fraction"] not in wear:
            return f"records[{j}]: wear_fraction {r['wear_fraction']} is not one of the log's {wear}"
    return None


def _read_log(jl: JsonLinesLog, schema: dict) -> tuple[dict | None, list[dict]]:
    check = _check_seed_line if schema is SEED_SCHEMA else None
    return jl.read(schema, key=lambda x: x["seed"], check=check)


def _same_run(old: dict | None, new: dict) -> bool:
    """Whether a log's header ``old`` is of the run ``new`` describes: the same settings, and the
    same policy for every seed both name (a run with more or fewer seeds is the same run)."""
    if not isinstance(old, dict) or not isinstance(old.get("policies"), dict):
        return False
    new = json.loads(json.dumps(new))
    rest = lambda h: {k: v for k, v in h.items() if k != "policies"}  # noqa: E731
    common = set(old["policies"]) & set(new["policies"])
    return rest(old) == rest(new) and all(old["policies"][k] == new["policies"][k] for k in common)


def _differences(old: dict | None, new: dict) -> str:
    """How the run a log's header ``old`` names differs from the run ``new`` (``X was, this run Y``)."""
    if not isinstance(old, dict):
        return "no header"
    new = json.loads(json.dumps(new))
    diff = [f"{k} {old.get(k)} (this run: {v})" for k, v in new.items() if k != "policies" and old.get(k) != v]
    pols = old.get("policies") if isinstance(old.get("policies"), dict) else {}
    if not diff:  # (the same settings, another policy: a seed's model elsewhere, or changed)
        diff = [f"seed {k}'s policy {_policy_id(pols[k])} (this run: {_policy_id(v)})" for k, v in
                new["policies"].items() if k in pols and pols[k] != v][:1]  # fmt: skip
    return ", ".join(diff) or "other settings"


def _policy_id(p: Any) -> str:
    """A log header's policy of one seed, in words (an external one: its file and hash)."""
    if isinstance(p, dict) and "sha256" in p:
        return f"{p.get('file')} sha256 {str(p['sha256'])[:12]}"
    return str(p)


SELECT = ("best", "final")
"""Which model of a trained seed the benchmark judges: ``best``, the checkpoint its validation
passes chose (``seed<k>/best/``, :mod:`train.validation`: never a test scenario), where the training
was validated; ``final``, the model at the end of training."""


def seed_model(out: Path, s: int, select: str = "best", validated: bool = True) -> str:
    """The model of seed ``s`` that the benchmark judges under ``select`` (:data:`SELECT`):
    ``seed<k>/best/model.zip`` where it exists, or before training where the training will be
    validated (``validated``); ``seed<k>/model.zip`` otherwise (a seed trained without validation,
    e.g. every run committed before the validation protocol)."""
    if select not in SELECT:
        raise ValueError(f"unknown model selection {select!r}; expected one of {SELECT}")
    d = out / f"seed{s}"
    final = d / "model.zip"
    if select == "best" and ((d / "best" / "model.zip").is_file() or (validated and not final.is_file())):
        return str(d / "best" / "model.zip")
    return str(final)


def _planned(agent: str, seeds: int, out: Path, select: str = "best", validated: bool = True) -> dict[int, str]:
    """The policy spec of every seed (before any training: :func:`policies` gives the same)."""
    if agent in CLASSICAL:
        return {s: agent for s in range(seeds)}
    return {s: seed_model(out, s, select, validated) for s in range(seeds)}


def _eval_key(agent: str, specs: dict, episodes: int, wear, scenarios: str) -> dict[str, Any]:
    return {"agent": agent, "episodes": episodes, "wear": list(wear), "scenarios": scenarios, "policies": specs}


def _life_key(specs: dict, max_landings: int | None) -> dict[str, Any]:
    return {"policies": specs, "max_landings": max_landings}


def check_out(
    out: Path,
    agent: str,
    seeds: int,
    episodes: int,
    wear,
    scenarios: str,
    timesteps: int | None,
    lifetime_landings: int | None,
    lifetime: bool,
    overwrite: bool = False,
    models: dict[int, dict] | None = None,
    select: str = "best",
) -> None:
    """Before any work: ``ValueError`` if DIR holds another run (another agent, other evaluation or
    lifetime settings, models of another configuration, externally trained policies that changed),
    unless ``overwrite``, which removes that run's logs, results and models (see the module
    docstring; never the ``--models`` policies). Every log line is checked. ``models``: an external
    run's :func:`_model_ids`."""
    cfg = None
    if agent not in CLASSICAL and models is None:
        from ..agent_config import load_config

        cfg = load_config(agent)
    validated = cfg is not None and usable_eval_every(timesteps or cfg.timesteps) > 0
    specs = _planned(agent, seeds, out, select, validated) if models is None else models
    keys = {"records.jsonl": _eval_key(agent, specs, episodes, wear, scenarios)}
    if agent != "pid":
        keys["pid_records.jsonl"] = _eval_key("pid", dict.fromkeys(specs, "pid"), episodes, wear, scenarios)
    if lifetime:
        keys["lifetimes.jsonl"] = _life_key(specs, lifetime_landings)
    other = []
    for name, key in keys.items():
        jl = JsonLinesLog(out / name)
        try:
            header, rows = _read_log(jl, LIFE_SCHEMA if name == "lifetimes.jsonl" else SEED_SCHEMA)
        except ValueError as exc:
            if not overwrite:
                raise
            other.append(str(exc))  # (replaced below)
            continue
        if (header is not None or rows) and not _same_run(header, key):
            other.append(f"{name} of another run: {_differences(header, key)}")
    if (out / "benchmark.json").is_file():
        try:
            doc = read_json_file(out / "benchmark.json", "benchmark results")
        except ValueError:
            if not overwrite:
                raise
            doc = {}
        was = {k: doc.get(k) for k in ("agent", "episodes", "wear")} if isinstance(doc, dict) else {}
        was["external"] = bool(isinstance(doc, dict) and doc.get("models"))
        now = {"agent": agent, "episodes": episodes, "wear": list(wear), "external": models is not None}
        if was != now:
            other.append(f"benchmark.json of another run: {_differences(was, {**now, 'policies': {}})}")
    seed_dirs = sorted(d for d in out.glob("seed*") if d.is_dir() and re.fullmatch(r"seed\d+", d.name))
    if models is not None:  # (OUT's seed folders are not this run's: the policies are in --models)
        seed_dirs = []
    foreign = []
    for d in seed_dirs:
        try:
            if cfg is None:
                raise ValueError(f"{d} holds a model, and {agent} has nothing to train")
            _complete(d, cfg, timesteps)
        except ValueError:
            if (d / "model.zip").exists() or (d / CHECKPOINT_DIR).exists():
                foreign.append(d)
    if foreign:
        other.append(f"models of another configuration in {', '.join(d.name for d in foreign)}")
    if not other:
        return
    if not overwrite:
        raise ValueError(
            f"{out} holds another configuration's benchmark run ({'; '.join(other)}): pass --overwrite to "
            "replace it, or give another --out"
        )
    for name in (*OUTPUTS, *LOGS):  # benchmark.json first (OUTPUTS ends with it)
        (out / name).unlink(missing_ok=True)
    for d in foreign:
        shutil.rmtree(d)


def _complete(model_dir: Path, cfg, timesteps: int | None) -> bool:
    """Whether ``model_dir`` holds a finished model of this configuration; ``ValueError`` if it holds
    one of another (a resumed benchmark must not mix configurations)."""
    meta = read_model_meta(model_dir / "model.zip") if (model_dir / "model.zip").exists() else None
    if not meta or meta.get("status") != "complete":
        return False
    want = {
        "algo": cfg.algo,
        "action_mode": cfg.action_mode,
        "env": cfg.env,
        "n_envs": cfg.n_envs,
        "timesteps": timesteps or cfg.timesteps,
        "normalize": cfg.normalize,
        "gamma": float(cfg.hyperparams.get("gamma", 0.99)),
        "hyperparams": {k: v for k, v in cfg.hyperparams.items() if k != "gamma"},
        "health_obs": cfg.health_obs,
        "brake_age": cfg.brake_age,
    }
    have = {k: meta.get(k) for k in want if k != "hyperparams"}
    have["health_obs"] = bool(meta.get("health_obs", False))  # models from before these settings: off
    have["hyperparams"] = (meta.get("settings") or {}).get("hyperparams", {})
    for key in ("wear_pricing", *SIM_OPTIONS):  # (None: the env's default)
        want[key] = getattr(cfg, key)
        have[key] = (meta.get("settings") or {}).get(key)
    if have != want:
        diff = {k: (have[k], want[k]) for k in want if have[k] != want[k]}
        raise ValueError(
            f"{model_dir} holds a model of another configuration (trained, wanted: {diff}); pass --overwrite to "
            "replace it, or give another --out"
        )
    return True


def _announce(tasks: list, seed_at: int, msg: str, log):
    """The tasks, logging ``msg`` with each task's seed as it is taken (run, or sent to Ray)."""
    for t in tasks:
        log(msg.format(t[seed_at]))
        yield t


def _map(fn, items, backend: str, workers: int, address: str | None):
    """``fn`` over ``items``: one after the other in this process (``local``), or as Ray tasks,
    yielded as each finishes (``ray``, :mod:`train.backends`)."""
    if backend == "local":
        return (fn(x) for x in items)
    from ..backends import imap_unordered

    return imap_unordered(fn, items, "ray", processes=workers, address=address, chunk=1)


def policies(
    agent: str,
    seeds: int,
    out: Path,
    workers: int,
    timesteps: int | None,
    log=print,
    backend: str = "local",
    address: str | None = None,
    storage: str | None = None,
    select: str = "best",
) -> dict[int, str]:
    """The policy spec of every seed (the model ``select`` picks, :func:`seed_model`), training the
    learned ones that are not complete yet (``local``: in ``workers`` processes; ``ray``: as Ray Tune
    trials, :func:`train.tuning.train_seeds`)."""
    if agent in CLASSICAL:
        return {s: agent for s in range(seeds)}
    from ..agent_config import load_config

    cfg = load_config(agent)
    todo = [s for s in range(seeds) if not _complete(out / f"seed{s}", cfg, timesteps)]
    every = usable_eval_every(timesteps or cfg.timesteps)
    if todo and backend == "ray":
        from ..sweeps import train_seeds

        log(f"brake benchmark: training {cfg.name} seeds {todo} as Ray Tune trials ({address or 'local Ray'})")
        train_seeds(cfg.path, todo, out, timesteps, workers, address, storage, every)
    elif todo:
        log(f"brake benchmark: training {cfg.name} seeds {todo} on {workers} worker(s)")
        from multiprocessing import get_context

        from ..backends import pool_context

        ctx = get_context(pool_context())  # (fork, but not once Ray runs in this process)
        with ProcessPoolExecutor(max_workers=max(1, min(workers, len(todo))), mp_context=ctx) as pool:
            futs = [
                pool.submit(train_config, cfg.path, s, str(out / f"seed{s}"), timesteps, None, every, edge_check=True)
                for s in todo
            ]
            for f in futs:
                f.result()
    return {s: seed_model(out, s, select, every > 0) for s in range(seeds)}


USABLE_EVALS = 20
"""Validation passes per benchmark training (every 5 % of its steps), from which each seed's time to
a usable anti-skid is read (:mod:`train.validation`); none for trainings under 100,000 steps
(``--quick``)."""


def usable_eval_every(steps: int) -> int:
    """The validation period of a benchmark training of ``steps`` steps (0: none)."""
    return 0 if steps < 100_000 else max(1, steps // USABLE_EVALS)


def time_to_usable(spec: str) -> dict | None:
    """A trained seed's time to a usable anti-skid (``model.json``'s ``time_to_usable``: the
    training steps and seconds at its first validation pass with every landing stopped and no
    lock), ``{"timesteps": None}`` if it was validated and never usable, None if never validated."""
    path = Path(spec)
    if path.parent.name == "best":  # the validation-selected checkpoint: its training's record
        path = path.parent.parent / path.name
    meta = read_model_meta(path) if str(spec).endswith(".zip") and path.is_file() else None
    if not meta or "time_to_usable" not in meta:
        return None
    return meta["time_to_usable"] or {"timesteps": None, "train_seconds": None}


def evaluate_seed(spec: str, seed: int, episodes: int, wear: tuple[float, ...], scenarios: str = "all") -> list[dict]:
    """Every test landing of one seed's policy (records of :func:`train.evaluate.evaluate`)."""
    from ..evaluation import evaluate

    out = []
    for e, es in enumerate(eval_seeds(seed, episodes)):
        records, _ = evaluate(spec, scenarios, es, wear=wear)
        out += [{**r, "seed": seed, "episode": e, "eval_seed": es} for r in records]
    return out


def _life_row(task: tuple) -> dict:
    s, spec, max_landings = task
    from ..policy_lifetime import run_policy_lifetime

    pol = "pid-env" if spec == "pid" else spec  # (pid-adaptive and models fly the env)
    r = run_policy_lifetime(pol, "nominal", EVAL_SEED_BASE + 100 * s, max_landings=max_landings or 1000)
    return {
        "seed": s,
        "landings": len(r["flag"]),
        "life_landings": r["life_landings"],
        "tire_replacements": r["tire_replacements"],
        "lock_events": r["lock_events"],
        "hums_alarms": len(r["flags"]),
        "false_alarms": r["false_alarms"],
        "rul_err_max": r["rul_err_max"],
    }


def lifetime_rows(
    specs: dict[int, str],
    max_landings: int | None,
    log=print,
    out: Path | None = None,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    ids: dict | None = None,
) -> list[dict]:
    """A whole nominal brake life with the HUMS for every seed's policy (appended to
    ``out/lifetimes.jsonl`` as each finishes; a rerun of the same experiment resumes)."""
    jl = JsonLinesLog(out / "lifetimes.jsonl") if out is not None else None
    key = _life_key(ids or specs, max_landings)
    done: dict[int, dict] = {}
    if jl is not None:
        done = _open_log(jl, key, LIFE_SCHEMA)
    todo = [(s, spec, max_landings) for s, spec in specs.items() if s not in done]
    msg = "brake benchmark: brake life of seed {} with the HUMS (" + f"{max_landings or 'all'} landings)"
    for row in _map(_life_row, _announce(todo, 0, msg, log), backend, workers, address):
        done[int(row["seed"])] = row
        if jl is not None:
            jl.append(row)
    return [done[s] for s in specs]


def run_benchmark(
    agent: str,
    seeds: int,
    out: Path,
    episodes: int = 2,
    wear: tuple[float, ...] = (0.0, 0.5, 0.9),
    workers: int = 2,
    timesteps: int | None = None,
    lifetime_landings: int | None = None,
    lifetime: bool = True,
    scenarios: str = "all",
    log=print,
    reps: int = 2000,
    pi_reps: int = 500,
    backend: str = "local",
    address: str | None = None,
    storage: str | None = None,
    overwrite: bool = False,
    models: Path | None = None,
    select: str = "best",
) -> dict[str, Any]:
    """The protocol of the module docstring; writes DIR's files and returns the JSON document.

    ``select``: which model of each trained seed is judged (:data:`SELECT`, :func:`seed_model`).

    ``models``: a folder of externally trained policies, one per training seed (:func:`model_sources`):
    ``agent`` is then their label and ``seeds`` is ignored (the seeds are the folder's); nothing is
    trained, and the run records where each seed's policy came from (path and SHA-256).

    ``backend="ray"``: training seeds as Ray Tune trials, evaluations and brake lives as Ray tasks on
    the cluster at ``address`` (a local Ray instance when None); the same numbers as ``local``.
    DIR holding another run raises ``ValueError`` before any work, unless ``overwrite``
    (:func:`check_out`); another benchmark writing into DIR raises ``ValueError`` at once. Ctrl-C
    raises :class:`brake_env.cli.Interrupted` saying what DIR keeps."""
    from ..backends import check_backend

    check_backend(backend)
    sources = None
    if models is not None:
        if agent in CLASSICAL:
            raise ValueError(f"--agent {agent} is a classical controller: --models gives another agent's policies")
        sources = model_sources(Path(models))
        seeds = len(sources)
    out.mkdir(parents=True, exist_ok=True)
    ids = _model_ids(sources) if sources is not None else None
    with JsonLinesLog(out / "records.jsonl").lock():  # (the run folder: one benchmark at a time)
        check_out(out, agent, seeds, episodes, wear, scenarios, timesteps, lifetime_landings, lifetime, overwrite, ids,
                  select)  # fmt: skip
        try:
            return _run_benchmark(agent, seeds, out, episodes, wear, workers, timesteps, lifetime_landings, lifetime,
                                  scenarios, log, reps, pi_reps, backend, address, storage, sources,
                                  select)  # fmt: skip
        except KeyboardInterrupt:
            from brake_env.cli import Interrupted

            raise Interrupted(_kept(out, agent, seeds, sources is not None)) from None


def _kept(out: Path, agent: str, seeds: int, external: bool = False) -> str:
    """What an interrupted benchmark keeps in DIR (what a rerun takes up)."""
    parts = []
    if agent not in CLASSICAL and not external:
        meta = [read_model_meta(out / f"seed{s}" / "model.zip") if (out / f"seed{s}" / "model.zip").exists() else None
                for s in range(seeds)]  # fmt: skip
        parts.append(f"{sum((m or {}).get('status') == 'complete' for m in meta)}/{seeds} models trained")
    for name, what in (("records.jsonl", "seeds evaluated"), ("lifetimes.jsonl", "brake lives flown")):
        try:
            n = len(JsonLinesLog(out / name).read()[1])
        except ValueError:
            n = 0
        parts.append(f"{n} {what} ({name})")
    res = "the results are an earlier run's" if (out / "benchmark.json").is_file() else "no results written"
    return f"kept in {out}: {', '.join(parts)}; {res}"


def _run_benchmark(agent, seeds, out, episodes, wear, workers, timesteps, lifetime_landings, lifetime, scenarios,
                   log, reps, pi_reps, backend, address, storage, sources=None,
                   select="best") -> dict[str, Any]:  # fmt: skip
    t0 = time.perf_counter()
    where = {"backend": backend, "workers": workers, "address": address}
    if sources is None:
        specs = policies(agent, seeds, out, workers, timesteps, log, backend, address, storage, select)
        ids = None
    else:
        specs = {s: src["spec"] for s, src in sources.items()}
        ids = _model_ids(sources)
        log(f"brake benchmark: {agent}: the policies of seeds {sorted(specs)} from {_models_dir(sources)}")
    records = _evaluated(agent, specs, episodes, wear, scenarios, out, log, ids=ids, **where)
    pid_specs = dict.fromkeys(specs, "pid")
    pid_records = (
        records
        if agent == "pid"
        else _evaluated("pid", pid_specs, episodes, wear, scenarios, out, log, "pid_records.jsonl", **where)
    )
    seed_list = sorted(specs)
    scs = [s for s in SCENARIO_NAMES if any(r["scenario"] == s for r in records)]
    mats = {name: score_matrix(records, seed_list, name, scs) for name in METRICS}
    pid_mats = {name: score_matrix(pid_records, seed_list, name, scs) for name in METRICS}
    aggregate = {name: iqm_ci(m, reps) for name, m in mats.items()}
    pid_aggregate = {name: iqm_ci(m, reps) for name, m in pid_mats.items()}
    # distances, times and wear differ by an order of magnitude between runways: also as ratios to
    # the PID's per-scenario mean, so that every scenario weighs the same in the IQM
    for name in RELATIVE:
        aggregate[f"{name}_vs_pid"] = iqm_ci(relative_to(mats[name], pid_mats[name]), reps)
    improvement = {}
    if agent != "pid":
        for name in ("return", "brake_life_used_pct", "tire_life_used_pct"):
            x = score_matrix(records, seed_list, name, scs)
            y = score_matrix(pid_records, seed_list, name, scs)
            higher = METRICS[name][1]
            improvement[name] = probability_of_improvement(x if higher else -x, y if higher else -y, pi_reps)
        x = score_matrix(records, seed_list, "brake_life_used_pct", scs) + score_matrix(
            records, seed_list, "tire_life_used_pct", scs
        )
        y = score_matrix(pid_records, seed_list, "brake_life_used_pct", scs) + score_matrix(
            pid_records, seed_list, "tire_life_used_pct", scs
        )
        improvement["brake_plus_tire_life_used_pct"] = probability_of_improvement(-x, -y, pi_reps)
    per_seed = []
    for s in seed_list:
        rs = [r for r in records if r["seed"] == s]
        src = {"sha256": sources[s]["sha256"]} if sources is not None else {}
        usable = time_to_usable(specs[s]) or {}  # (None: the seed was not validated while it trained)
        per_seed.append({"seed": s, "policy": specs[s], **src, "landings": len(rs),
                         **{n: _metric(rs, n) for n in METRICS}, "validated": bool(usable),
                         "usable_after_steps": usable.get("timesteps"),
                         "usable_after_s": usable.get("train_seconds")})  # fmt: skip
    families = family_rows(records, seed_list)
    by_wear = {}
    for w in wear:  # the same aggregates on the new, the mid-life and the worn brake alone
        rw = [r for r in records if r["wear_fraction"] == w]
        pw = [r for r in pid_records if r["wear_fraction"] == w]
        mw = {name: score_matrix(rw, seed_list, name, scs) for name in WEAR_METRICS}
        agg_w = {name: iqm_ci(m, reps) for name, m in mw.items()}
        for name in ("stopping_distance_m", "brake_life_used_pct", "tire_life_used_pct"):
            agg_w[f"{name}_vs_pid"] = iqm_ci(relative_to(mw[name], score_matrix(pw, seed_list, name, scs)), reps)
        by_wear[str(w)] = agg_w
    # the acceptance count: seeds whose every test landing stopped with no lock
    clean = [p["seed"] for p in per_seed if p["stop_rate"] == 1.0 and p["lock_rate"] == 0.0]
    life = lifetime_rows(specs, lifetime_landings, log, out, ids=ids, **where) if lifetime else []
    wall = time.perf_counter() - t0
    before = read_json_file(out / "benchmark.json", "benchmark results") if (out / "benchmark.json").is_file() else {}
    same_run = before.get("agent") == agent and before.get("seeds") == seed_list and before.get("wear") == list(wear)
    wall_total = wall + float(before.get("wall_s_total", before.get("wall_s", 0.0))) if same_run else wall
    doc = {
        "agent": agent,
        "seeds": seed_list,
        "episodes": episodes,
        "wear": list(wear),
        "eval_seeds": {s: eval_seeds(s, episodes) for s in seed_list},
        "scenarios": scs,
        "aggregate": aggregate,
        "pid_aggregate": pid_aggregate,
        "probability_of_improvement_over_pid": improvement,
        "per_seed": per_seed,
        "families": families,
        "by_wear": by_wear,
        "seeds_all_stopped_no_lock": clean,
        "selected": None if sources is not None or agent in CLASSICAL else select,
        "lifetimes": life,
        **({"models": {"dir": _models_dir(sources), "sources": sources}} if sources else {}),
        "wall_s": wall,
        "wall_s_total": wall_total,
    }
    from brake_env.files import atomic_write_text

    figures = _figures(doc, records, pid_records, reps)  # (the slow part, before any output is replaced)
    for name in OUTPUTS:  # benchmark.json first: the set of an earlier run is not left half-replaced
        (out / name).unlink(missing_ok=True)
    write_csv(out / "seeds.csv", per_seed)
    write_csv(out / "families.csv", families)
    if life:
        write_csv(out / "lifetimes.csv", life)
    md = summary_markdown(doc)
    atomic_write_text(out / "summary.md", md + "\n")
    write_figures(out, figures)
    write_json(out / "benchmark.json", doc)
    return doc


def _eval_task(task: tuple) -> dict:
    spec, s, episodes, wear, scenarios = task
    return {"seed": s, "records": evaluate_seed(spec, s, episodes, wear, scenarios)}


def _evaluated(
    agent,
    specs,
    episodes,
    wear,
    scenarios,
    out: Path,
    log,
    name: str = "records.jsonl",
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    ids: dict | None = None,
) -> list[dict]:
    """Evaluate every seed not yet in ``out/name`` (appended as each seed finishes) and return all
    (``ids``: what the log's header records of each seed's policy, default its spec)."""
    jl = JsonLinesLog(out / name)
    kept = _open_log(jl, _eval_key(agent, ids or specs, episodes, wear, scenarios), SEED_SCHEMA)
    rows = list(kept.values())
    done = set(kept)
    todo = [(spec, s, episodes, tuple(wear), scenarios) for s, spec in specs.items() if s not in done]
    msg = f"brake benchmark: evaluating {agent} seed {{}} ({episodes} episode(s) x {len(wear)} wear(s))"
    for rec in _map(_eval_task, _announce(todo, 1, msg, log), backend, workers, address):
        jl.append(rec)
        rows.append(rec)
    by_seed = {int(r["seed"]): r["records"] for r in rows}
    return [rec for s in sorted(specs) for rec in by_seed[s]]


def _open_log(jl: JsonLinesLog, key: dict, schema: dict) -> dict[int, dict]:
    """The lines (by seed) of the log ``jl`` of this run (``key``: its header), started if there is
    none; a log of another run raises ``ValueError`` (:func:`check_out` removed it if told to). A
    run with new seeds rewrites the log's header to name them too (atomically, every line kept)."""
    header, rows = _read_log(jl, schema)
    if header is None and not rows:
        jl.start(key)
        return {}
    if not _same_run(header, key):
        raise ValueError(f"{jl.path} is the log of another configuration ({_differences(header, key)}): pass "
                         "--overwrite to replace it, or give another --out")  # fmt: skip
    new = json.loads(json.dumps(key))
    if set(new["policies"]) - set(header["policies"]):
        jl.rewrite({**new, "policies": {**header["policies"], **new["policies"]}}, rows)
    return {int(r["seed"]): r for r in rows}


__all__ = [
    "METRICS", "MODEL_SUFFIXES", "RELATIVE", "RETURN_MAX", "SIDECAR_SUFFIXES", "STOPPED_ONLY", "WEAR_COLUMNS",
    "WEAR_METRICS", "check_spaces", "family_rows", "format_ci", "iqm_ci", "model_sources", "plot_benchmark",
    "probability_of_improvement", "relative_to", "score_matrix", "sha256_file", "summary_markdown",
    "wear_rows", "wear_table",
]  # fmt: skip
"""The submodules' names re-exported here (``from train.protocol import iqm_ci``)."""
