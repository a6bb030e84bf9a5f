"""Monte Carlo over brake lives with the full HUMS pipeline (``brake life monte-carlo K``, paper 4).

Seeds 0..K-1 of both profiles (or nominal lives against lives with a fault), each life one of
:mod:`train.lives` (the reference PID's compiled fast path) or of any controller
(:mod:`train.policy_lifetime`), flown in lockstep chunks on all cores or on Ray; every finished life
is appended to a JSON Lines log (a run resumes), and the statistics come out as markdown + JSON.
"""

from __future__ import annotations

import functools
import json
import os
import re
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli
from brake_env.files import Field, JsonLinesLog, jsonable

from .lifetime_record import PROFILES
from .lives import run_lifetime_with_hums, run_lives_with_hums

# ---- Monte Carlo -----------------------------------------------------------------------
_SUMMARY_KEYS = (
    "profile",
    "seed",
    "life_landings",
    "onset_landing",
    "window_n",
    "flags",
    "first_flag",
    "false_alarms",
    "detection_delay",
    "missed_after_first_flag",
    "rul_err_max",
    "rul_err_rms",
    "mu_b_err_max",
    "mu_b_err_rms",
    "rul_err_max_before_onset",
    "max_abs_z_healthy",
    "min_abs_z_after_first_flag",
    "z_critical",
    "tire_replacements",
    "tires_used",
    "lock_events",
    "elapsed_s",
    "faults",
    "fault_names",
    "sensor_fault_landings",
    "rul_err_max_after_detection",
    "rul_interval_coverage",
    "alpha_lambda",
    "prognostic_horizon",
    "relative_accuracy",
)
_POLICY_KEYS = ("policy", "action_mode", "worn_out", "landings_flown", "landings_stopped", "landings_locked",
                "landings_time_limit", "mean_stopping_distance_m")  # fmt: skip
"""What a life under a --policy adds to its Monte Carlo summary (the controller's landings)."""

_COUNT, _NUM = Field("int", low=0), Field("number", nullable=True, low=0)
LIFE_SCHEMA = {
    "group": Field("str", required=False),
    "profile": Field("str", choices=PROFILES),
    "seed": Field("int", low=0),
    "life_landings": Field("int", nullable=True, low=1),
    "onset_landing": Field("int", nullable=True, low=1),
    "window_n": Field("int", nullable=True, low=1),
    "flags": Field("list"),
    "first_flag": Field("int", nullable=True, low=1),
    "false_alarms": _COUNT,
    "detection_delay": Field("int", nullable=True, low=0),
    "missed_after_first_flag": _COUNT,
    "rul_err_max": Field("number", low=0),
    "rul_err_rms": Field("number", low=0),
    "mu_b_err_max": _NUM,
    "mu_b_err_rms": _NUM,
    "rul_err_max_before_onset": _NUM,
    "max_abs_z_healthy": _NUM,
    "min_abs_z_after_first_flag": _NUM,
    "z_critical": Field("number", nullable=True, low=0),
    "tire_replacements": Field("int", required=False, nullable=True, low=0),
    "tires_used": Field("number", required=False, nullable=True, low=0),
    "lock_events": Field("int", required=False, nullable=True, low=0),
    "elapsed_s": Field("number", required=False, nullable=True),
}
"""The schema of a Monte Carlo life in the ``--lives`` log (older logs lack the tire's fields)."""
POLICY_LIFE_SCHEMA = {
    **LIFE_SCHEMA,
    "policy": Field("str"),
    "landings_flown": Field("int", nullable=True, low=0),
    "landings_stopped": _COUNT,
    "landings_locked": _COUNT,
    "landings_time_limit": _COUNT,
    "mean_stopping_distance_m": _NUM,
}
"""A life under a ``--policy`` (its controller's landings as well)."""


def _life_key(x: dict[str, Any]) -> tuple[str, int]:
    return (x.get("group", x["profile"]), x["seed"])


def read_lives(log: JsonLinesLog, groups=None, policy: bool = False) -> tuple[dict | None, list[dict[str, Any]]]:
    """(header, lives) of a Monte Carlo log (or a chunk's spool file), every life checked
    (:data:`LIFE_SCHEMA`; ``groups``: the run's group labels) and none twice: ``ValueError`` naming
    ``LOG:LINE`` otherwise."""
    labels = None if groups is None else [g for g, _, _ in groups]

    def check(x: dict[str, Any], header) -> str | None:  # noqa: ARG001
        g = x.get("group", x["profile"])
        if labels is not None and g not in labels:
            return f"group {g!r} is not one of this run's groups {labels}"
        flags, n = x["flags"], x["life_landings"] or x.get("landings_flown")
        if not all(isinstance(f, int) and not isinstance(f, bool) and 1 <= f <= (n or f) for f in flags):
            return f"'flags' must be landings 1..{n}, got {flags[:8]}"
        if x["first_flag"] != (flags[0] if flags else None):
            return f"'first_flag' {x['first_flag']} is not the first of 'flags' {flags[:8]}"
        if x["false_alarms"] > len(flags):
            return f"'false_alarms' {x['false_alarms']} is more than the {len(flags)} flags"
        return None

    return log.read(POLICY_LIFE_SCHEMA if policy else LIFE_SCHEMA, key=_life_key, check=check)


def _mc_summary(label: str, r: dict[str, Any]) -> dict[str, Any]:
    # through JSON, so that a life read back from the log on --resume is the very same value
    keys = (*_SUMMARY_KEYS, *(_POLICY_KEYS if "policy" in r else ()))
    out = {"group": label, **{k: r.get(k) for k in keys}}
    if "policy" not in r and r.get("worn_out") is False:  # (a PID life a fault kept from wearing out)
        out.update(life_landings=None, worn_out=False, landings_flown=len(r["flag"]))
    return json.loads(json.dumps(jsonable(out)))


def _mc_task(args: tuple) -> dict[str, Any]:
    """One life of the Monte Carlo, alone (the path every life took before the lockstep lives)."""
    return _mc_chunk([args])[0] if args[5] is not None else _mc_life(args)


def _mc_life(args: tuple) -> dict[str, Any]:
    label, profile, faults, seed, dparams, _ = args
    return _mc_summary(label, run_lifetime_with_hums(profile, seed, detector_params=dparams, faults=faults))


def _mc_chunk(chunk: list[tuple], spool: str | None = None) -> list[dict[str, Any]]:
    """A chunk of the Monte Carlo's lives flown together in lockstep: the compiled PID's
    (:func:`run_lives_with_hums`) or a policy's (:func:`train.policy_lifetime.run_policy_lives`,
    ``policy``: its :func:`policy_args`). With ``spool`` (a folder) each life is also appended to
    the chunk's own JSON Lines file there as it ends (:func:`_spool_file`), so that an interrupted
    run keeps the lives of chunks that did not finish."""
    dparams, pol = chunk[0][4], chunk[0][5]
    sp = None
    if spool is not None:
        sp = JsonLinesLog(_spool_file(Path(spool), chunk[0][0], chunk[0][3]))
        sp.start({"kind": "brake-lifetime monte carlo chunk"})
    lives = [(p, s, f) for _, p, f, s, _, _ in chunk]
    out: list[dict[str, Any] | None] = [None] * len(chunk)
    if pol is None:
        it = run_lives_with_hums(lives, lanes=len(chunk), detector_params=dparams)
    else:
        from .policy_lifetime import run_policy_lives

        it = run_policy_lives(pol["policy"], lives, len(chunk), pol["action_mode"], pol["algo"], pol["max_landings"],
                              dparams, pol["vecnormalize"], pol["env"])  # fmt: skip
    for j, r in it:
        out[j] = _mc_summary(chunk[j][0], r)
        if sp is not None:
            sp.append(out[j])
    return out


def _spool_file(spool: Path, group: str, seed: int) -> Path:
    """The spool file of the chunk whose first life is (group, seed)."""
    return spool / (re.sub(r"[^A-Za-z0-9_.+-]", "_", f"{group}-{seed}") + ".jsonl")


def _merge_spool(spool: Path, jl: JsonLinesLog, done: dict, groups=None, policy: bool = False) -> None:
    """Move the lives of the chunk spool files into the log (those not in it yet) and delete them."""
    for f in sorted(spool.glob("*.jsonl")):
        _, lives = read_lives(JsonLinesLog(f), groups, policy)
        for x in lives:
            key = _life_key(x)
            if key not in done:
                done[key] = x
                jl.append(x)
        f.unlink()


def policy_args(
    policy: str, action_mode=None, algo=None, vecnormalize=None, env=None, max_landings: int = 1000
) -> dict[str, Any]:
    """The Monte Carlo's controller other than the compiled PID (:func:`monte_carlo`'s ``policy``):
    a :func:`train.policies.load_policy` spec and its options, JSON-ready (the log's header names it)."""
    return {"policy": str(policy), "action_mode": action_mode, "algo": algo,
            "vecnormalize": None if vecnormalize is None else str(vecnormalize), "env": env,
            "max_landings": int(max_landings)}  # fmt: skip


def mc_chunks(todo: list, lanes: int, workers: int) -> list[list]:
    """The lives in chunks of at most ``lanes`` (each flown in lockstep by one worker), at least
    one per worker where there are enough lives."""
    size = max(1, min(lanes, -(-len(todo) // max(1, workers))))
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def imap_lives(
    one, chunk, todo: list, lanes: int | None, backend: str, processes: int | None, address: str | None
) -> Iterator[list]:
    """The results of the lives ``todo`` as they finish, in batches: ``one(task)`` per life with
    ``lanes == 1``, else ``chunk(tasks)`` over chunks of at most ``lanes`` lives
    (:func:`mc_chunks`; default :data:`baselines.lockstep.DEFAULT_LANES`), each flown in lockstep by
    one worker of ``backend`` (:func:`train.backends.imap_unordered`). Closing the iterator stops
    the workers."""
    from baselines.lockstep import DEFAULT_LANES, check_count

    from .backends import imap_unordered

    lanes = DEFAULT_LANES if lanes is None else check_count("lanes", lanes)
    if lanes == 1:
        it = imap_unordered(one, todo, backend, processes=processes, address=address)
    else:
        workers = processes or os.cpu_count() or 1
        if backend == "ray" and address is not None:  # the cluster's CPUs share the chunks
            from .backends import cluster_cpus, ray_init

            ray_init(address)
            workers = cluster_cpus()
        it = imap_unordered(chunk, mc_chunks(todo, lanes, workers), backend, processes=processes, address=address,
                            chunk=1)  # fmt: skip

    def batches():
        try:
            for x in it:
                yield [x] if lanes == 1 else x
        finally:
            it.close()

    return batches()


def mc_groups(faults=None) -> list[tuple[str, str, str]]:
    """The Monte Carlo's groups of lives: (label, profile, fault spec). Without ``faults`` the
    paper's nominal and faulty profiles; with them nominal lives and lives with those faults."""
    from brake_env.faults import parse_faults

    fs = parse_faults(faults)
    if not fs:
        return [("nominal", "nominal", ""), ("faulty", "faulty", "")]
    return [("nominal", "nominal", ""), ("+".join(fs.names()), "nominal", fs.spec)]


def _mc_header(detector_params, groups=None, policy=None) -> dict[str, Any]:
    d = detector_params
    h = {"kind": "brake-lifetime monte carlo", "window": d.window, "alternative": d.alternative, "alpha": d.alpha}
    if groups is not None and groups != mc_groups():
        h["groups"] = [list(g) for g in groups]  # (logs of the paper's two profiles keep their header)
    if policy is not None:
        h["policy"] = policy  # (logs of the compiled PID keep their header)
    return h


def monte_carlo(
    k: int,
    processes: int | None = None,
    progress: bool = True,
    detector_params=None,
    log: Path | None = None,
    resume: bool = False,
    faults=None,
    backend: str = "local",
    address: str | None = None,
    lanes: int | None = None,
    policy: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Seeds 0..k-1 of both profiles (or, with ``faults``, of nominal lives and lives with those
    faults, :func:`mc_groups`) in parallel; per-life summaries and per-group statistics.

    With ``log`` every finished life is appended to that JSON Lines file as it finishes; with
    ``resume`` the lives already in it are kept and only the missing ones are run (the log's
    detector settings must match). Ctrl-C stops the workers and raises :class:`brake_env.cli.Interrupted`
    with what was kept. The result does not depend on how often the run was interrupted.

    ``backend``: ``"local"`` (``processes`` fork workers) or ``"ray"`` (Ray tasks over chunks of
    lives on the cluster at ``address``, :mod:`train.backends`; a local Ray instance of ``processes``
    CPUs when ``address`` is None). Both give the same lives.

    ``lanes``: lives each worker flies at once in lockstep (:mod:`baselines.lockstep`; default
    :data:`baselines.lockstep.DEFAULT_LANES`, with a ``policy``
    :data:`train.policy_lifetime.MIN_ROWS`); every chunk of lives is saved to the log when it ends,
    and (local backend or local Ray) each of its lives to the chunk's spool file beside the log
    (``LOG.spool/``) as it ends, so that Ctrl-C or a killed run loses no finished life: the next
    ``resume`` takes them from there. ``lanes=1`` flies them one by one. The lives are the same
    either way.

    ``policy``: fly another controller than the compiled PID (:func:`policy_args`: a built-in
    policy or an SB3 model, whose predictions are batched across the lanes,
    :func:`train.policy_lifetime.run_policy_lives`); a life stops at end of life or after its
    ``max_landings``. Its lives too are the same whatever the lanes, processes and backend; a policy
    flies at most :data:`train.policy_lifetime.MIN_ROWS` (64) lanes per worker, so that every
    prediction has the same number of rows.
    """
    if log is not None:
        with JsonLinesLog(log).lock():  # (the log and its spool: one writer)
            return _monte_carlo(k, processes, progress, detector_params, log, resume, faults, backend, address,
                                lanes, policy)  # fmt: skip
    return _monte_carlo(k, processes, progress, detector_params, log, resume, faults, backend, address, lanes, policy)


def _monte_carlo(k, processes, progress, detector_params, log, resume, faults, backend, address, lanes, policy):
    from brake_env.cli import Interrupted
    from monitor import DetectorParams

    from .backends import check_backend

    dparams = detector_params or DetectorParams()
    groups = mc_groups(faults)
    tasks = [(g, p, f, s, dparams, policy) for g, p, f in groups for s in range(k)]
    done: dict[tuple[str, int], dict[str, Any]] = {}
    jl = JsonLinesLog(log) if log is not None else None
    if jl is not None:
        header = _mc_header(dparams, groups, policy)
        if resume:
            old, lives = read_lives(jl, groups, policy is not None)
            if old is None and lives:
                raise ValueError(f"{log} has no header: not a Monte Carlo log of brake life monte-carlo")
            if old is not None and old != header:
                raise ValueError(
                    f"{log} was written with other settings (detector, groups or policy: {old}); "
                    f"cannot resume it with {header}"
                )
            done = {_life_key(x): x for x in lives}
            if old is None:
                jl.start(header)
        else:
            jl.start(header)
    spool = None
    if jl is not None and (backend == "local" or address is None):  # (the workers share this file system)
        spool = log.with_name(log.name + ".spool")
        if resume and spool.is_dir():
            _merge_spool(spool, jl, done, groups, policy is not None)  # the lives of chunks a killed run did not finish
        shutil.rmtree(spool, ignore_errors=True)
        spool.mkdir(parents=True)
    todo = [t for t in tasks if (t[0], t[3]) not in done]
    check_backend(backend)
    processes = processes or os.cpu_count() or 1
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        where = f"{processes} processes" if backend == "local" else f"Ray {address or 'local'}"
        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=f"Monte Carlo ({where})", unit="life")
    from baselines.lockstep import DEFAULT_LANES

    chunk = _mc_chunk if spool is None else functools.partial(_mc_chunk, spool=str(spool))
    if policy is not None:  # (a policy predicts for MIN_ROWS rows at a time: as many lanes by default)
        from baselines.lockstep import check_count

        from .policy_lifetime import MIN_ROWS

        lanes = MIN_ROWS if lanes is None else min(check_count("lanes", lanes), MIN_ROWS)  # (the same lives)
    lives_iter = imap_lives(_mc_task, chunk, todo, lanes, backend, processes, address)
    try:
        for batch in lives_iter:
            for life in batch:
                done[(life["group"], life["seed"])] = life
                if jl is not None:
                    jl.append(life)
                if bar is not None:
                    bar.update(1)
            if spool is not None and batch:
                _spool_file(spool, batch[0]["group"], batch[0]["seed"]).unlink(missing_ok=True)
    except KeyboardInterrupt:
        lives_iter.close()
        if spool is not None:
            _merge_spool(spool, jl, done, groups, policy is not None)
        kept = f"{len(done)}/{len(tasks)} lives saved in {log}" if jl else "no --lives log: nothing was kept"
        raise Interrupted(kept) from None
    finally:
        lives_iter.close()
        if bar is not None:
            bar.close()
    if spool is not None:
        shutil.rmtree(spool, ignore_errors=True)
    wall = time.perf_counter() - t0
    lives = [done[(g, s)] for g, _, _, s, _, _ in tasks]
    stats = {g: profile_stats([x for x in lives if x.get("group", x["profile"]) == g]) for g, _, _ in groups}
    return {
        "k": k,
        "processes": processes,
        "lanes": lanes or DEFAULT_LANES,
        "backend": backend,
        "wall_s": wall,
        "groups": [g for g, _, _ in groups],
        "faults": groups[1][2],
        "policy": policy,
        "stats": stats,
        "lives": lives,
    }


def mean_ci(x, confidence: float = 0.95) -> list[float] | None:
    """Bootstrap confidence interval of the mean (scipy.stats.bootstrap, percentile method, fixed seed
    so that the table is reproducible); None for fewer than 2 values, the value itself if all equal."""
    from scipy import stats

    x = np.asarray(x, dtype=float)
    if x.size < 2:
        return None
    if np.all(x == x[0]):
        return [float(x[0]), float(x[0])]
    res = stats.bootstrap(
        (x,), np.mean, confidence_level=confidence, n_resamples=9999, method="percentile", rng=np.random.default_rng(0)
    )
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def _num(v) -> float:
    return float("nan") if v is None else float(v)


def profile_stats(lives: list[dict[str, Any]]) -> dict[str, Any]:
    """A group's statistics. The life statistics are over the lives that wore out (``life_n`` of
    them): a life a policy flew to its ``max_landings`` without wearing the brake out has no life
    length, and counts in ``lives_not_worn_out`` (None where every life wore out), not in the mean."""
    import warnings

    with warnings.catch_warnings():  # (lives too short to fill the window: NaN statistics, said as NaN)
        warnings.simplefilter("ignore", RuntimeWarning)
        return _profile_stats(lives)


def _profile_stats(lives: list[dict[str, Any]]) -> dict[str, Any]:
    life = np.array([x["life_landings"] for x in lives if x["life_landings"] is not None], float)
    fa = np.array([x["false_alarms"] for x in lives])
    s: dict[str, Any] = {
        "n": len(lives),
        "life_n": int(life.size),
        "life_mean": float(life.mean()) if life.size else None,
        "life_std": float(life.std()) if life.size else None,
        "life_mean_ci95": mean_ci(life),
        "life_min": int(life.min()) if life.size else None,
        "life_max": int(life.max()) if life.size else None,
        "false_alarms_total": int(fa.sum()),
        "lives_with_false_alarm": int((fa > 0).sum()),
        "false_alarms_per_life": float(fa.mean()),
        "missed_after_first_flag_total": int(sum(x["missed_after_first_flag"] for x in lives)),
        "rul_err_max": float(max(x["rul_err_max"] for x in lives)),
        "rul_err_rms": float(np.sqrt(np.mean([x["rul_err_rms"] ** 2 for x in lives]))),
        "mu_b_err_max": float(np.nanmax([_num(x["mu_b_err_max"]) for x in lives])),
        "mu_b_err_rms": float(np.sqrt(np.nanmean([_num(x["mu_b_err_rms"]) ** 2 for x in lives]))),
        "max_abs_z_healthy": float(np.nanmax([_num(x["max_abs_z_healthy"]) for x in lives])),
        "z_critical": lives[0]["z_critical"] if lives else None,
        # the tire over the brake's life (lives logged before tire wear existed count as NaN)
        "tires_used_per_life": float(np.mean([_num(x.get("tires_used")) for x in lives])),
        "tire_replacements_per_life": float(np.mean([_num(x.get("tire_replacements")) for x in lives])),
        "lock_events_total": int(np.nansum([_num(x.get("lock_events")) for x in lives])),
    }
    if any(x.get("worn_out") is False for x in lives):  # (PID lives capped at the safety stop)
        s["lives_not_worn_out"] = len(lives) - int(life.size)
    if lives and "landings_flown" in lives[0] and "policy" in lives[0]:  # a policy's lives: what the controller did
        flown = sum(x["landings_flown"] or x["life_landings"] or 0 for x in lives)
        stopped = [x for x in lives if x["landings_stopped"]]
        s["lives_not_worn_out"] = len(lives) - int(life.size)
        s["landings"] = int(flown)
        s["landings_locked_frac"] = float(sum(x["landings_locked"] for x in lives) / max(flown, 1))
        s["landings_time_limit_frac"] = float(sum(x["landings_time_limit"] for x in lives) / max(flown, 1))
        # over the stopped landings only (a life's mean weighted by its stopped landings)
        s["mean_stopping_distance_m"] = (
            float(sum(x["mean_stopping_distance_m"] * x["landings_stopped"] for x in stopped)
                  / sum(x["landings_stopped"] for x in stopped)) if stopped else None
        )  # fmt: skip
    if lives and lives[0]["onset_landing"] is not None:
        d = [x["detection_delay"] for x in lives]
        dd = np.array([v for v in d if v is not None], float)
        s["detected"] = int(dd.size)
        s["detection_delay_mean"] = float(dd.mean()) if dd.size else None
        s["detection_delay_mean_ci95"] = mean_ci(dd)
        s["detection_delay_median"] = float(np.median(dd)) if dd.size else None
        s["detection_delay_max"] = float(dd.max()) if dd.size else None
        # (the onset landing and the 6 after it: delay 0-6, as brake faults counts it)
        s["detected_within_7"] = int((dd <= 6).sum())
        s["detected_within_7_frac"] = float((dd <= 6).sum() / len(lives))
        before = np.array([_num(x["rul_err_max_before_onset"]) for x in lives])  # (NaN: a fault from landing 1)
        s["rul_err_max_before_onset"] = float(np.nanmax(before)) if np.isfinite(before).any() else None
        zs = [x["min_abs_z_after_first_flag"] for x in lives if x["min_abs_z_after_first_flag"] is not None]
        s["min_abs_z_after_first_flag"] = float(min(zs)) if zs else None
    return s


def _fmt(v, spec: str) -> str:
    """The kit's table formatter (:func:`brake_env.cli.format_number`), ``-`` also for None."""
    return cli.UNDEFINED if v is None else cli.format_number(v, spec)


def _ci(c) -> str:
    return "-" if c is None else f"[{_fmt(c[0], '.1f')}, {_fmt(c[1], '.1f')}]"


def _life(s: dict[str, Any]) -> str:
    if s["life_mean"] is None:
        return "- (no life wore out)"
    txt = f"{_fmt(s['life_mean'], '.1f')} {_ci(s['life_mean_ci95'])} ({s['life_min']}-{s['life_max']})"
    return txt if s["life_n"] == s["n"] else f"{txt} over {s['life_n']} worn-out lives"


def markdown_table(mc: dict[str, Any]) -> str:
    second = mc.get("groups", ["nominal", "faulty"])[1]
    n, f = mc["stats"]["nominal"], mc["stats"][second]
    rows = [
        ("lives", n["n"], f["n"]),
        ("life, landings: mean [95 % bootstrap CI] (min-max)", _life(n), _life(f)),
        (
            "false alarms per life (flags before onset for faulty)",
            _fmt(n["false_alarms_per_life"], ".3f"),
            _fmt(f["false_alarms_per_life"], ".3f"),
        ),
        ("lives with a false alarm", n["lives_with_false_alarm"], f["lives_with_false_alarm"]),
        ("detected lives", "-", f"{f['detected']}/{f['n']}"),
        (
            "detection delay after onset: mean [95 % CI] / median / max",
            "-",
            "-"
            if f.get("detection_delay_mean") is None
            else f"{_fmt(f['detection_delay_mean'], '.2f')} {_ci(f['detection_delay_mean_ci95'])} / "
            f"{_fmt(f['detection_delay_median'], '.0f')} / {_fmt(f['detection_delay_max'], '.0f')}",
        ),
        ("first flag within 7 landings of onset", "-", f"{_fmt(100 * f['detected_within_7_frac'], '.0f')} %"),
        (
            "unflagged windows after the first flag (all lives)",
            n["missed_after_first_flag_total"],
            f["missed_after_first_flag_total"],
        ),
        (
            "largest \\|Z\\| while healthy (faulty: before onset) / threshold",
            f"{_fmt(n['max_abs_z_healthy'], '.2f')} / {_fmt(mc['stats']['nominal'].get('z_critical', 4.42), '.2f')}",
            _fmt(f["max_abs_z_healthy"], ".2f"),
        ),
        (
            "smallest \\|Z\\| after the first flag",
            "-",
            _fmt(f.get("min_abs_z_after_first_flag"), ".2f"),
        ),
        (
            "RUL error max / RMS",
            f"{_fmt(n['rul_err_max'], '.4f')} / {_fmt(n['rul_err_rms'], '.4f')}",
            f"{_fmt(f['rul_err_max'], '.4f')} / {_fmt(f['rul_err_rms'], '.4f')}",
        ),
        ("RUL error max before onset", "-", _fmt(f.get("rul_err_max_before_onset"), ".4f")),
        (
            "mean mu_b estimation error max / RMS",
            f"{_fmt(n['mu_b_err_max'], '.4f')} / {_fmt(n['mu_b_err_rms'], '.4f')}",
            f"{_fmt(f['mu_b_err_max'], '.4f')} / {_fmt(f['mu_b_err_rms'], '.4f')}",
        ),
    ]
    if "landings" in n:  # a policy's lives: what the controller did, and the lives still flying
        dist = [_fmt(x["mean_stopping_distance_m"], ".1f") for x in (n, f)]
        ends = [
            f"{_fmt(100 * x['landings_locked_frac'], '.1f')} % / {_fmt(100 * x['landings_time_limit_frac'], '.1f')} %"
            for x in (n, f)
        ]
        rows[1:1] = [
            ("lives not worn out after the landing cap", n["lives_not_worn_out"], f["lives_not_worn_out"]),
            ("landings flown", n["landings"], f["landings"]),
            ("landings locked / time limit", *ends),
            ("mean stopping distance (stopped landings), m", *dist),
        ]
    cols = [("what", "", ""), ("nominal", "nominal", ""), ("faulty", second, "")]
    out = [cli.markdown_table([dict(zip(("what", "nominal", "faulty"), r, strict=True)) for r in rows], cols)]
    who = f"policy {mc['policy']['policy']}, " if mc.get("policy") else ""
    out.append(f"\n{who}{mc['k']} seeds per profile, {mc['processes']} processes, wall {mc['wall_s']:.1f} s")
    return "\n".join(out)
