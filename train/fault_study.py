"""The library of ``brake faults``: every fault of the fault library over K seeds, the monitor judged on each.

Each fault is flown on brake lives of the reference PID (fast path) with the HUMS (sensor
validation, anomaly detector, health-state estimator), in its standard scenario:

* sensor, actuator and runway faults act on landings 41-50 of a healthy brake (the lives stop
  at landing ``--window-end`` = 80: the fault, its aftermath and a full detector window after it);
* brake faults act from landing 51 to the end of life (``accelerated_wear`` is the paper's fault);
* ``nominal``: healthy lives to the end of life (the false-alarm reference).

Per fault (over its K lives; landings 1-based):

* ``detection_rate``: lives with an alarm of the right kind in the fault's landings (a sensor flag
  for sensor and actuator faults, a brake-anomaly flag for brake faults);
* ``detection_delay``: mean landings from the onset to that first alarm (0: the onset landing);
* ``false_alarm_rate``: alarms of either kind per landing before the onset;
* ``classification_accuracy``: of the alarms raised in the fault's landings, the fraction of the
  right kind (sensor vs brake); ``suspect_accuracy``: of the sensor flags, the fraction naming the
  faulted sensor first (the pressure chain for actuator faults);
* ``brake_flags_in_window`` (sensor, actuator and runway faults): brake-anomaly flags from the
  onset to the end of the flown landings, per life (0 is the target: a sensor is not a brake);
* ``rul_err_max`` over the flown landings, and for brake faults ``rul_err_after_detection`` (from 10
  landings after the first flag), ``rul_coverage`` (the 90 % interval's, over the same landings),
  ``isolation_accuracy`` (the flagged lives whose last report names the fault's hypothesis,
  :mod:`monitor.hypotheses`; for runway faults the fault's landings reported as ``runway``), and
  ProgPy's ``alpha_lambda`` (alpha 0.2), ``prognostic_horizon`` and ``relative_accuracy``
  (:func:`monitor.prognostics.prognostics_metrics`), means over the lives.

It also replays the window Z-test (the paper's detector, without the sequential one) on the
recorded (c_e, mu_b) pairs of the nominal and brake-fault lives over a grid of significance
levels alpha and windows N: the detection rate within 7 landings of the onset against the false
alarms per nominal life (``roc.png``).

A fault may be a combination ``A+B`` of faults of one class (or sensor with actuator faults):
each of them acts in the standard scenario (the onsets are brake faults', not the name's).

Outputs in ``--out``: ``faults.json``, ``faults.csv``, ``faults.md``, ``roc.csv``, ``faults.png``,
``roc.png`` (all of one run: a run removes the previous outputs before it writes its own,
``faults.json`` last); lives are logged to ``lives.jsonl`` as they finish, under a header naming
the run's faults and ``--window-end``, and a rerun of that configuration resumes (more ``--seeds``
fly the new lives only); another configuration is refused unless ``--overwrite``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.faults import fault_class
from brake_env.files import Field, JsonLinesLog, atomic_open, atomic_write_text, check_record, non_finite, write_json

from .outputs import markdown_table, write_csv, write_figures

WINDOW = (41, 50)
"""Landings the sensor, actuator and runway faults act on."""
BRAKE_ONSET = 51
EXPECTED = {"sensor": "sensor", "actuator": "sensor", "brake": "brake", "runway": None}
"""The alarm each fault class should raise (actuator faults: the pressure chain's sensor flag)."""
ALPHAS = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)
WINDOWS = (1, 2, 3, 5, 8)


def _base(name: str) -> str:
    return name.split(":", 1)[0]


def _parts(name: str) -> list[str]:
    """The faults of a name (``A+B``: two faults acting together)."""
    return [p.strip() for p in name.split("+")]


def _class(name: str) -> str:
    """The class of fault ``name`` (``nominal`` for the healthy lives); a combination's faults
    share one standard scenario and expected alarm: one class, or sensor with actuator faults
    (the first one's class). ``ValueError`` for an unknown fault or another mix."""
    if name == "nominal":
        return "nominal"
    classes = [fault_class(_base(p).strip()) for p in _parts(name)]
    if len(set(classes)) > 1 and not set(classes) <= {"sensor", "actuator"}:
        raise ValueError(
            f"faults of classes {sorted(set(classes))} have different standard scenarios "
            "(sensor, actuator and runway faults act on landings 41-50, brake faults from 51) or alarms: "
            "give them as separate faults"
        )
    return classes[0]


def fault_spec(name: str) -> str:
    """The fault's standard scenario (see the module docstring); ``name`` may carry its own
    magnitudes (``pressure_bias:bias=-5e5``), the onsets are the standard ones, for each fault of a
    combination ``A+B``; ``ValueError`` for a name that gives its own onset or end."""
    if name == "nominal":
        return ""
    _class(name)
    specs = []
    for part in _parts(name):
        base, _, args = part.partition(":")
        base = base.strip()
        standard = (
            {"onset_landing": BRAKE_ONSET}
            if fault_class(base) == "brake"
            else {"onset_landing": WINDOW[0], "end_landing": WINDOW[1]}
        )
        kept = []
        for a in (a.strip() for a in args.split(",") if a.strip()):
            key, _, value = a.partition("=")
            key = key.strip()
            if key in ("onset_landing", "end_landing"):
                try:
                    same = float(value) == standard.get(key)
                except ValueError:
                    same = False
                if not same:  # (the standard value itself, as a profile file may give it, is accepted)
                    raise ValueError(
                        "brake faults sets onset_landing and end_landing (the standard scenario: "
                        f"{', '.join(f'{k}={v}' for k, v in standard.items())}): give {base} its magnitudes only"
                    )
                continue
            kept.append(a)
        args = ",".join(kept)
        extra = f"{args}," if args else ""
        if fault_class(base) == "brake":
            if base == "accelerated_wear":
                specs.append(f"{base}:{args}" if args else base)
            else:
                specs.append(f"{base}:{extra}onset_landing={BRAKE_ONSET}")
        else:
            specs.append(f"{base}:{extra}onset_landing={WINDOW[0]},end_landing={WINDOW[1]}")
    return "+".join(specs)


def _cap(name: str, window_end: int) -> int | None:
    """Landings flown of a life of fault ``name``: a sensor, actuator or runway fault's life stops
    at ``window_end``; the others run to the end of the brake's life."""
    return window_end if _class(name) in ("sensor", "actuator", "runway") else None


def _pipeline():
    from monitor import HUMSPipeline

    return HUMSPipeline(on_invalid="skip")  # a trace the monitor cannot use is counted, not fatal


def _life(args: tuple) -> dict[str, Any]:
    """One life of one fault (in a worker), alone: the compact per-life result."""
    name, seed, window_end = args
    from .lives import run_lifetime_with_hums

    r = run_lifetime_with_hums(
        "nominal", seed, faults=fault_spec(name), max_landings=_cap(name, window_end), pipeline=_pipeline()
    )
    return _row(name, seed, r)


def _lives(chunk: list[tuple]) -> list[dict[str, Any]]:
    """A chunk of (fault, seed) lives flown together in lockstep (:func:`train.lifetime.run_lives_with_hums`)."""
    from .lives import run_lives_with_hums

    lives = [("nominal", seed, fault_spec(name), _cap(name, end)) for name, seed, end in chunk]
    out: list[dict[str, Any] | None] = [None] * len(chunk)
    for j, r in run_lives_with_hums(lives, lanes=len(chunk), pipeline=_pipeline()):
        out[j] = _row(chunk[j][0], chunk[j][1], r)
    return out


def _row(name: str, seed: int, r: dict[str, Any]) -> dict[str, Any]:
    """The compact per-life result of one life's record ``r`` (fault ``name``, seed ``seed``)."""
    from brake_env.faults import parse_faults

    cls = _class(name)
    short = cls in ("sensor", "actuator", "runway")
    n = len(r["flag"])
    fs = parse_faults(fault_spec(name)).faults  # (the onsets the life flew: the earliest fault's counts)
    onset = min(f.onset_landing for f in fs) if fs else n + 1  # nominal: every landing is "before"
    end = max(f.end_landing or n for f in fs) if short else n
    brake = [bool(f) for f in r["flag"]]
    sensor = [bool(f) for f in r["sensor_fault"]]
    sus = [s.split(",")[0] if s else "" for s in r["suspected"]]
    hyps = r.get("hypothesis", [])
    before = slice(0, min(onset - 1, n))
    inside = range(onset - 1, min(end, n))
    out: dict[str, Any] = {
        "fault": name,
        "class": cls,
        "seed": int(seed),
        "landings": n,
        "worn_out": bool(r.get("worn_out", True)),
        "false_alarms_before_onset": int(sum(brake[before]) + sum(sensor[before])),
        "landings_before_onset": before.stop,
        "brake_flags_inside": int(sum(brake[k] for k in inside)),
        "sensor_flags_inside": int(sum(sensor[k] for k in inside)),
        "brake_flags_after_onset": int(sum(brake[onset - 1 :])),
        "sensor_flags_after_onset": int(sum(sensor[onset - 1 :])),
        "right_suspect": 0,
        "invalid_landings": int(sum(1 for v in r.get("valid", []) if not v)),
        "rul_err_max": float(r["rul_err_max"]),
        "rul_err_after_detection": r.get("rul_err_max_after_detection"),
        "rul_coverage": r.get("rul_interval_coverage"),
        "alpha_lambda": r.get("alpha_lambda"),
        "prognostic_horizon": r.get("prognostic_horizon"),
        "relative_accuracy": r.get("relative_accuracy"),
        "hypothesis": _final_hypothesis(r),
        "runway_inside": int(sum(1 for k in inside if k < len(hyps) and hyps[k] == "runway")),
        "landings_inside": len(inside),
    }
    want = EXPECTED.get(cls)
    hit = [k for k in inside if (brake[k] if want == "brake" else sensor[k] if want == "sensor" else False)]
    out["detected"] = bool(hit)
    out["delay"] = (hit[0] - (onset - 1)) if hit else None
    if cls in ("sensor", "actuator"):  # the faulted sensors (the pressure chain for an actuator fault)
        targets = {getattr(f, "sensor", None) or "pressure" for f in fs}
        out["right_suspect"] = int(sum(1 for k in inside if sensor[k] and sus[k] in targets))
    if name == "nominal" or cls == "brake":  # the pairs for the detector replay
        out["pairs"] = [[c, m] for c, m, t in zip(r["c_e_est"], r["mu_b_est"], r["tested"], strict=True) if t]
        out["pair_landings"] = [i + 1 for i, t in enumerate(r["tested"]) if t]
    return json.loads(json.dumps(out))


def _final_hypothesis(r: dict[str, Any]) -> str | None:
    """The most probable brake hypothesis of the bank at the life's last report after a brake flag
    (a landing judged ``runway`` is not the bank's; None without a flag)."""
    if not any(r["flag"]):
        return None
    hyps = [h for h in r.get("hypothesis", []) if h and h != "runway"]
    return hyps[-1] if hyps else None


def _isolation(name: str, lives: list[dict[str, Any]]) -> float | None:
    """Of the brake fault's flagged lives, the fraction whose final hypothesis is the fault's own
    (:data:`monitor.hypotheses.FAULT_OF`); for a runway fault, the fraction of its landings
    reported as ``runway``; None for another class, a combination or no flag."""
    from monitor.hypotheses import FAULT_OF

    want = FAULT_OF.get(_base(name)) if "+" not in name else None
    if want == "runway":  # (per landing: the fault's landings reported as another runway)
        n = sum(x.get("landings_inside", 0) for x in lives)
        return sum(x.get("runway_inside", 0) for x in lives) / n if n else None
    got = [x.get("hypothesis") for x in lives if x.get("hypothesis")]
    if want is None or not got:
        return None
    return sum(h == want for h in got) / len(got)


def _aggregate(name: str, lives: list[dict[str, Any]]) -> dict[str, Any]:
    cls = lives[0]["class"]
    k = len(lives)
    delays = [x["delay"] for x in lives if x["delay"] is not None]
    before = sum(x["landings_before_onset"] for x in lives)
    inside = sum(x["brake_flags_inside"] + x["sensor_flags_inside"] for x in lives)
    want = EXPECTED.get(cls)
    right = sum(x["brake_flags_inside"] if want == "brake" else x["sensor_flags_inside"] for x in lives)
    sflags = sum(x["sensor_flags_inside"] for x in lives)
    vals = lambda key: [x[key] for x in lives if x.get(key) is not None]  # noqa: E731
    row = {
        "fault": name,
        "class": cls,
        "lives": k,
        "detection_rate": (sum(x["detected"] for x in lives) / k) if want else None,
        "detected_within_7": (sum(x["delay"] is not None and x["delay"] <= 6 for x in lives) / k) if want else None,
        "detection_delay": float(np.mean(delays)) if delays else None,
        "detection_delay_max": int(max(delays)) if delays else None,
        "false_alarm_rate": sum(x["false_alarms_before_onset"] for x in lives) / before if before else None,
        "classification_accuracy": (right / inside) if want and inside else None,
        "suspect_accuracy": (sum(x["right_suspect"] for x in lives) / sflags) if cls in ("sensor", "actuator")
        and sflags else None,
        "brake_flags_in_window": (sum(x["brake_flags_after_onset"] for x in lives) / k)
        if cls in ("sensor", "actuator", "runway") else None,
        "rul_err_max": float(max(x["rul_err_max"] for x in lives)),
        "rul_err_after_detection": float(max(vals("rul_err_after_detection"))) if vals("rul_err_after_detection")
        else None,
        "rul_coverage": float(np.mean(vals("rul_coverage"))) if vals("rul_coverage") else None,
        "alpha_lambda": float(np.mean(vals("alpha_lambda"))) if vals("alpha_lambda") else None,
        "prognostic_horizon": float(np.mean(vals("prognostic_horizon"))) if vals("prognostic_horizon") else None,
        "relative_accuracy": float(np.mean(vals("relative_accuracy"))) if vals("relative_accuracy") else None,
        "isolation_accuracy": _isolation(name, lives),
    }  # fmt: skip
    if name == "nominal":
        row["false_alarm_rate"] = sum(x["false_alarms_before_onset"] for x in lives) / max(before, 1)
        row["brake_alarms_per_life"] = sum(x["brake_flags_after_onset"] for x in lives) / k
    return row


def roc(lives: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The detector replayed on recorded pairs over ALPHAS x WINDOWS: false alarms per nominal life
    and, per brake fault, the rate of lives flagged within 7 landings of the onset."""
    from monitor import AnomalyDetector, DetectorParams
    from monitor.gmm import NominalWearModel

    model = NominalWearModel.load()
    brake_faults = sorted({x["fault"] for x in lives if x["class"] == "brake"})
    rows = []
    for n in WINDOWS:
        for a in ALPHAS:
            det = AnomalyDetector.from_model(model, DetectorParams(alpha=a, window=n))

            def flags(x, det=det):
                det.reset()
                return [land for (c, m), land in zip(x["pairs"], x["pair_landings"], strict=True)
                        if det.update(c, m).flag]  # fmt: skip

            nom = [x for x in lives if x["fault"] == "nominal"]
            row: dict[str, Any] = {
                "window": n,
                "alpha": a,
                "false_alarms_per_life": float(np.mean([len(flags(x)) for x in nom])) if nom else None,
            }
            for f in brake_faults:
                fl = [x for x in lives if x["fault"] == f]
                row[f"{f}_detected_within_7"] = float(
                    np.mean([any(BRAKE_ONSET <= g <= BRAKE_ONSET + 6 for g in flags(x)) for x in fl])
                )
            rows.append(row)
    return rows


OUTPUTS = ("faults.csv", "faults.md", "roc.csv", "faults.png", "roc.png", "faults.json")
"""What a run writes into ``--out`` (``faults.json`` last: there, the set is complete)."""

_INT0 = Field("int", low=0)
LIFE_SCHEMA = {
    "fault": Field("str"),
    "class": Field("str", choices=("nominal", *sorted(set(EXPECTED)))),
    "seed": _INT0,
    "landings": Field("int", low=1),
    "worn_out": Field("bool"),
    "false_alarms_before_onset": _INT0,
    "landings_before_onset": _INT0,
    "brake_flags_inside": _INT0,
    "sensor_flags_inside": _INT0,
    "brake_flags_after_onset": _INT0,
    "sensor_flags_after_onset": _INT0,
    "right_suspect": _INT0,
    "invalid_landings": _INT0,
    "rul_err_max": Field("number", low=0),
    "rul_err_after_detection": Field("number", nullable=True, low=0),
    "rul_coverage": Field("number", nullable=True, low=0, high=1),
    "alpha_lambda": Field("number", nullable=True, low=0, high=1),
    "prognostic_horizon": Field("number", required=False, nullable=True, low=0),
    "relative_accuracy": Field("number", required=False, nullable=True),
    "hypothesis": Field("str", required=False, nullable=True),
    "runway_inside": Field("int", required=False, low=0),
    "landings_inside": Field("int", required=False, low=0),
    "detected": Field("bool"),
    "delay": Field("int", nullable=True, low=0),
    "pairs": Field("list", required=False),
    "pair_landings": Field("list", required=False),
}
"""The schema of a life in ``lives.jsonl`` (:func:`_row`)."""


def _check_life(x: dict[str, Any], header: dict[str, Any] | None) -> str | None:
    specs = (header or {}).get("specs") or {}
    if x["fault"] not in specs:
        return f"fault {x['fault']!r} is not one of the log's faults {sorted(specs)}"
    if x["class"] in ("nominal", "brake") and not ("pairs" in x and "pair_landings" in x):
        return "missing 'pairs' (the detector's recorded pairs of a nominal or brake-fault life)"
    if x["landings_before_onset"] > x["landings"]:
        return f"'landings_before_onset' {x['landings_before_onset']} is more than the {x['landings']} landings"
    if x["false_alarms_before_onset"] > 2 * x["landings_before_onset"]:  # (a brake and a sensor flag each)
        return "more false alarms than landings before the onset"
    return None


def _describe(h: dict[str, Any] | None) -> str:
    if not isinstance(h, dict) or h.get("kind") != "brake-faults":
        return "not brake-faults lives"
    return f"faults {', '.join(h.get('specs') or {})}, --window-end {h.get('window_end')}"


def _results_of(out: Path) -> dict[str, Any] | None:
    """The configuration of the results in ``out`` (``faults.json``'s specs and window end; None if
    there are none or they cannot be read)."""
    from brake_env.files import read_json_file

    try:
        doc = read_json_file(out / "faults.json", "brake-faults results")
        return {"specs": doc["specs"], "window_end": doc["window_end"]}
    except (ValueError, KeyError, TypeError):
        return None


def _remove_outputs(out: Path) -> None:
    for name in reversed(OUTPUTS):  # faults.json first: no complete-looking set is left half-replaced
        (out / name).unlink(missing_ok=True)


def _open_log(out: Path, header: dict[str, Any], overwrite: bool) -> tuple[JsonLinesLog, list[dict[str, Any]]]:
    """The run's lives log (held under its lock by the caller) and the lives already in it: those of
    this configuration's earlier runs; a log (or outputs) of another configuration is refused unless
    ``overwrite``, which starts afresh (the outputs of the run before removed first)."""
    jl = JsonLinesLog(out / "lives.jsonl")
    if not overwrite:  # (a log being replaced is not read: a bad line in it does not stop --overwrite)
        old, rows = jl.read(LIFE_SCHEMA, key=lambda x: (x["fault"], x["seed"]), check=_check_life)
        if old == json.loads(json.dumps(header)):
            return jl, rows
        if old is not None or rows:
            raise ValueError(
                f"{jl.path} holds the lives of another run ({_describe(old)}), not of this one "
                f"({_describe(header)}): pass --overwrite to replace it, or give another --out"
            )
        stale = [n for n in OUTPUTS if (out / n).exists()]
        if stale and _results_of(out) != {k: header[k] for k in ("specs", "window_end")}:
            raise ValueError(
                f"{out} holds brake faults results ({', '.join(stale)}) of another run, without their lives.jsonl: "
                "pass --overwrite to replace them, or give another --out"
            )
    _remove_outputs(out)  # (before the new log: no output of the run before stays beside it)
    jl.start(header)
    return jl, []


def run(
    names: list[str],
    seeds: int,
    out: Path,
    processes: int | None,
    window_end: int,
    progress: bool,
    backend: str = "local",
    address: str | None = None,
    lanes: int | None = None,
    overwrite: bool = False,
) -> dict:
    """The fault table (module docstring); resumes from ``out/lives.jsonl`` (a log of this
    configuration; another one raises ``ValueError`` unless ``overwrite``). ``lanes``: lives each
    worker flies at once in lockstep (default :data:`baselines.lockstep.DEFAULT_LANES`; 1: one by
    one); the lives are the same either way. Ctrl-C raises :class:`brake_env.cli.Interrupted`
    saying how many lives the log keeps."""
    out.mkdir(parents=True, exist_ok=True)
    header = {"kind": "brake-faults", "window_end": window_end, "specs": {n: fault_spec(n) for n in names}}
    with JsonLinesLog(out / "lives.jsonl").lock():
        jl, done_rows = _open_log(out, header, overwrite)
        done = {(x["fault"], x["seed"]): x for x in done_rows}
        try:
            return _run(names, seeds, out, processes, window_end, progress, backend, address, lanes, header, jl,
                        done)  # fmt: skip
        except KeyboardInterrupt:
            from brake_env.cli import Interrupted

            kept = sum((n, s) in done for n in names for s in range(seeds))
            tables = "the tables were not written" if kept < len(names) * seeds else "the tables may be incomplete"
            raise Interrupted(f"{kept}/{len(names) * seeds} lives saved in {jl.path}; {tables}") from None


def _run(names, seeds, out, processes, window_end, progress, backend, address, lanes, header, jl, done) -> dict:
    tasks = [(n, s, window_end) for n in names for s in range(seeds) if (n, s) not in done]
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(names) * seeds, initial=len(names) * seeds - len(tasks), desc="brake faults", unit="life")
    from .montecarlo import imap_lives

    lives_iter = imap_lives(_life, _lives, tasks, lanes, backend, processes, address)
    try:
        for batch in lives_iter:
            for life in batch:
                done[(life["fault"], life["seed"])] = life
                jl.append(life)
                if bar is not None:
                    bar.update(1)
    finally:
        lives_iter.close()
        if bar is not None:
            bar.close()
    lives = [done[(n, s)] for n in names for s in range(seeds)]
    rows = [_aggregate(n, [x for x in lives if x["fault"] == n]) for n in names]
    roc_rows = roc(lives)
    doc = {"seeds": seeds, "window": list(WINDOW), "window_end": window_end, "brake_onset": BRAKE_ONSET,
           "specs": header["specs"], "faults": rows, "roc": roc_rows, "wall_s": time.perf_counter() - t0}  # fmt: skip
    figures = _figures(doc)  # (the slow part, before any output is replaced)
    _remove_outputs(out)
    write_csv(out / "faults.csv", rows)
    write_csv(out / "roc.csv", roc_rows)
    md = markdown_table(rows, COLUMNS)
    atomic_write_text(out / "faults.md", md + "\n")
    write_figures(out, figures)
    write_json(out / "faults.json", doc)
    return doc


COLUMNS = [
    ("fault", "fault", ""),
    ("class", "class", ""),
    ("detection_rate", "detected", ".2f"),
    ("detected_within_7", "within 7 landings", ".2f"),
    ("detection_delay", "delay [landings]", ".2f"),
    ("false_alarm_rate", "false alarms / landing before onset", ".4f"),
    ("classification_accuracy", "sensor-vs-brake accuracy", ".3f"),
    ("suspect_accuracy", "right sensor", ".3f"),
    ("brake_flags_in_window", "brake flags / life", ".2f"),
    ("rul_err_max", "RUL error max", ".3f"),
    ("rul_err_after_detection", "RUL error after detection", ".3f"),
    ("rul_coverage", "90 % interval coverage", ".3f"),
    ("isolation_accuracy", "right hypothesis", ".2f"),
    ("alpha_lambda", "alpha-lambda (0.2)", ".2f"),
    ("prognostic_horizon", "prognostic horizon [landings]", ".0f"),
    ("relative_accuracy", "relative accuracy", ".2f"),
]


_RATES = ("detection_rate", "detected_within_7", "false_alarm_rate", "classification_accuracy", "suspect_accuracy",
          "rul_coverage", "isolation_accuracy", "alpha_lambda")  # fmt: skip
_ROW_SCHEMA = {
    "fault": Field("str"),
    "class": Field("str"),
    "lives": Field("int", low=0),
    **{k: Field("number", required=False, nullable=True, low=0, high=1) for k in _RATES},
    **{
        k: Field("number", required=False, nullable=True, low=0)
        for k, _, _ in COLUMNS
        if k not in (*_RATES, "fault", "class", "relative_accuracy")
    },  # fmt: skip
    "relative_accuracy": Field("number", required=False, nullable=True, high=1),
}
"""A row of ``faults.json``'s ``faults`` table: what :data:`COLUMNS` prints, each in its range."""


def check_results(doc: Any) -> str | None:
    """Why ``doc`` (a parsed ``faults.json``) is not what :func:`run` writes, naming the field, or None."""
    if not isinstance(doc, dict):
        return f"the document must be a JSON object, got {json.dumps(doc)[:40]}"
    bad = non_finite(doc)
    if bad is not None:
        return f"{bad} is not a finite number (NaN or infinity)"
    why = check_record(doc, {"seeds": Field("int", low=1), "faults": Field("list", items=_ROW_SCHEMA)})
    if why is None and not doc["faults"]:
        why = "'faults' is empty"
    return why


def plot(doc: dict, out: Path) -> None:
    """faults.png (detection rate and delay per fault) and roc.png, each written atomically."""
    for name, png in _figures(doc).items():
        with atomic_open(out / name, "wb") as f:
            f.write(png)


def _figures(doc: dict) -> dict[str, bytes]:
    """The PNG files of :func:`plot` (by name), drawn with matplotlib's own settings
    (:func:`train.lives.rc_file_style`: not the larger fonts ProgPy sets on import)."""
    from .lives import rc_file_style

    with rc_file_style():
        return _draw_figures(doc)


def _draw_figures(doc: dict) -> dict[str, bytes]:
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in doc["faults"] if r["detection_rate"] is not None]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    x = np.arange(len(rows))
    colors = {"sensor": "C0", "actuator": "C1", "brake": "C3"}
    a1.bar(x, [r["detection_rate"] for r in rows], color=[colors[r["class"]] for r in rows])
    a1.set_ylabel("detection rate")
    a1.set_ylim(0, 1.05)
    a2.bar(x, [np.nan if r["detection_delay"] is None else r["detection_delay"] for r in rows],
           color=[colors[r["class"]] for r in rows])  # fmt: skip
    a2.set_ylabel("delay [landings]")
    a2.set_xticks(x, [r["fault"] for r in rows], rotation=70, fontsize=8)
    a1.set_title(f"brake-faults: {doc['seeds']} lives per fault (blue sensor, orange actuator, red brake)")
    fig.tight_layout()
    pngs = {"faults.png": io.BytesIO(), "roc.png": io.BytesIO()}
    fig.savefig(pngs["faults.png"], format="png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    brake = [k for k in doc["roc"][0] if k.endswith("_detected_within_7")]
    for i, n in enumerate(WINDOWS):  # a colour per window, a marker per brake fault
        rr = [r for r in doc["roc"] if r["window"] == n]
        for b, mk in zip(brake, "osd^v", strict=False):
            ax.plot([r["false_alarms_per_life"] for r in rr], [r[b] for r in rr], marker=mk, color=f"C{i}",
                    label=f"N={n} {b[:-18]}", alpha=0.8)  # fmt: skip
    ax.set_xscale("symlog", linthresh=0.01)
    ax.set_xlabel("false alarms per nominal life")
    ax.set_ylabel("lives flagged within 7 landings of onset")
    ax.set_title("anomaly detector over alpha (points) and window N")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(pngs["roc.png"], format="png", dpi=110)
    plt.close(fig)
    return {k: v.getvalue() for k, v in pngs.items()}
