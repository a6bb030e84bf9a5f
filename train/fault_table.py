"""``brake-faults``: every fault of the fault library over K seeds, the monitor judged on each.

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
  landings after the first flag), ``rul_coverage`` (90 % interval), ``alpha_lambda`` (0.2).

It also replays the anomaly detector on the recorded (c_e, mu_b) pairs of the nominal and brake-
fault lives over a grid of significance levels alpha and windows N: the detection rate within 7
landings of the onset against the false alarms per nominal life (``roc.png``).

Outputs in ``--out``: ``faults.json``, ``faults.csv``, ``faults.md``, ``roc.csv``, ``faults.png``,
``roc.png``; lives are logged to ``lives.jsonl`` as they finish and a rerun resumes.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli
from brake_env.faults import FAULT_NAMES, fault_class
from brake_env.files import JsonLinesLog, atomic_open, atomic_write_text, write_json

from .common import markdown_table, write_csv

WINDOW = (41, 50)
"""Landings the sensor, actuator and runway faults act on."""
BRAKE_ONSET = 51
EXPECTED = {"sensor": "sensor", "actuator": "sensor", "brake": "brake", "runway": None}
"""The alarm each fault class should raise (actuator faults: the pressure chain's sensor flag)."""
ALPHAS = (1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2)
WINDOWS = (1, 2, 3, 5, 8)


def _base(name: str) -> str:
    return name.split(":", 1)[0]


def fault_spec(name: str) -> str:
    """The fault's standard scenario (see the module docstring); ``name`` may carry its own
    magnitudes (``pressure_bias:bias=-5e5``), the onsets are the standard ones."""
    if name == "nominal":
        return ""
    base, _, args = name.partition(":")
    extra = f"{args}," if args else ""
    if fault_class(base) == "brake":
        if base == "accelerated_wear":
            return f"{base}:{args}" if args else base
        return f"{base}:{extra}onset_landing={BRAKE_ONSET}"
    return f"{base}:{extra}onset_landing={WINDOW[0]},end_landing={WINDOW[1]}"


def _cap(name: str, window_end: int) -> int | None:
    """Landings flown of a life of fault ``name``: a sensor, actuator or runway fault's life stops
    at ``window_end``; the others run to the end of the brake's life."""
    cls = "nominal" if name == "nominal" else fault_class(_base(name))
    return window_end if cls in ("sensor", "actuator", "runway") else None


def _pipeline():
    from monitor import HUMSPipeline

    return HUMSPipeline(on_invalid="skip")  # a trace the monitor cannot use is counted, not fatal


def _life(args: tuple) -> dict[str, Any]:
    """One life of one fault (in a worker), alone: the compact per-life result."""
    name, seed, window_end = args
    from .lifetime import run_lifetime_with_hums

    r = run_lifetime_with_hums(
        "nominal", seed, faults=fault_spec(name), max_landings=_cap(name, window_end), pipeline=_pipeline()
    )
    return _row(name, seed, r)


def _lives(chunk: list[tuple]) -> list[dict[str, Any]]:
    """A chunk of (fault, seed) lives flown together in lockstep (:func:`train.lifetime.run_lives_with_hums`)."""
    from .lifetime import run_lives_with_hums

    lives = [("nominal", seed, fault_spec(name), _cap(name, end)) for name, seed, end in chunk]
    out: list[dict[str, Any] | None] = [None] * len(chunk)
    for j, r in run_lives_with_hums(lives, lanes=len(chunk), pipeline=_pipeline()):
        out[j] = _row(chunk[j][0], chunk[j][1], r)
    return out


def _row(name: str, seed: int, r: dict[str, Any]) -> dict[str, Any]:
    """The compact per-life result of one life's record ``r`` (fault ``name``, seed ``seed``)."""
    cls = "nominal" if name == "nominal" else fault_class(_base(name))
    short = cls in ("sensor", "actuator", "runway")
    n = len(r["flag"])
    onset = WINDOW[0] if short else BRAKE_ONSET if cls == "brake" else n + 1  # nominal: every landing is "before"
    end = WINDOW[1] if short else n
    brake = [bool(f) for f in r["flag"]]
    sensor = [bool(f) for f in r["sensor_fault"]]
    sus = [s.split(",")[0] if s else "" for s in r["suspected"]]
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
    }
    want = EXPECTED.get(cls)
    hit = [k for k in inside if (brake[k] if want == "brake" else sensor[k] if want == "sensor" else False)]
    out["detected"] = bool(hit)
    out["delay"] = (hit[0] - (onset - 1)) if hit else None
    if cls in ("sensor", "actuator"):
        target = _base(name).split("_")[0] if cls == "sensor" else "pressure"
        out["right_suspect"] = int(sum(1 for k in inside if sensor[k] and sus[k] == target))
    if name == "nominal" or cls == "brake":  # the pairs for the detector replay
        out["pairs"] = [[c, m] for c, m, t in zip(r["c_e_est"], r["mu_b_est"], r["tested"], strict=True) if t]
        out["pair_landings"] = [i + 1 for i, t in enumerate(r["tested"]) if t]
    return json.loads(json.dumps(out))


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
) -> dict:
    """The fault table (module docstring); resumes from ``out/lives.jsonl``. ``lanes``: lives each
    worker flies at once in lockstep (default :data:`baselines.lockstep.DEFAULT_LANES`; 1: one by
    one); the lives are the same either way."""
    out.mkdir(parents=True, exist_ok=True)
    jl = JsonLinesLog(out / "lives.jsonl")
    header = {"kind": "brake-faults", "window_end": window_end, "specs": {n: fault_spec(n) for n in names}}
    old, done_rows = jl.read()
    if old != json.loads(json.dumps(header)):
        jl.start(header)
        done_rows = []
    done = {(x["fault"], x["seed"]): x for x in done_rows if x["fault"] in names}
    tasks = [(n, s, window_end) for n in names for s in range(seeds) if (n, s) not in done]
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(names) * seeds, initial=len(names) * seeds - len(tasks), desc="brake-faults", unit="life")
    from .lifetime import imap_lives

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
    write_json(out / "faults.json", doc)
    write_csv(out / "faults.csv", rows)
    write_csv(out / "roc.csv", roc_rows)
    md = markdown_table(rows, COLUMNS)
    atomic_write_text(out / "faults.md", md + "\n")
    plot(doc, out)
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
]


def plot(doc: dict, out: Path) -> None:
    """faults.png (detection rate and delay per fault) and roc.png, each written atomically."""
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
    with atomic_open(out / "faults.png", "wb") as f:
        fig.savefig(f, format="png", dpi=110)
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
    with atomic_open(out / "roc.png", "wb") as f:
        fig.savefig(f, format="png", dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = cli.parser("brake-faults", __doc__)
    ap.add_argument("--seeds", type=cli.positive_int, default=50, help="lives per fault (seeds 0..K-1; default 50)")
    ap.add_argument(
        "--faults", default="all", help="comma-separated fault names (default: every fault, unless --fault is given)"
    )
    ap.add_argument(
        "--fault",
        action="append",
        type=cli.fault_arg,  # (NAME:key=value,... or @file.json holding one fault)
        default=[],
        metavar="NAME:key=value,...",
        help="a fault with its own magnitudes, in the standard scenario (repeatable), e.g. pressure_bias:bias=-5e5",
    )
    ap.add_argument("--window-end", type=cli.positive_int, default=80, help="last landing of the short lives")
    ap.add_argument("--out", type=cli.output_dir, default=Path("results/faults"), help="output folder")
    cli.add_processes(ap)
    cli.add_backend(ap)
    ap.add_argument(
        "--lanes",
        type=cli.positive_int,
        default=None,
        help="lives each worker flies at once in lockstep (default 64; 1: one by one; the same lives)",
    )
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--show", type=Path, default=None, metavar="DIR", help="print the table of a finished run in DIR")
    return cli.run(ap, _main, argv)


def _main(args) -> int:
    cli.check_backend_args(args)
    if args.show is not None:
        from brake_env.files import read_json_file

        try:
            doc = read_json_file(args.show / "faults.json", "brake-faults results")
            print(markdown_table(doc["faults"], COLUMNS))
        except (ValueError, KeyError, TypeError) as exc:
            raise cli.UsageError(f"--show {args.show}: {exc}") from None
        return 0
    names = list(FAULT_NAMES) if args.faults == "all" else [f.strip() for f in args.faults.split(",") if f.strip()]
    if args.fault and args.faults == "all":
        names = []
    for spec in args.fault:
        try:
            from brake_env.faults import parse_faults

            parse_faults(fault_spec(spec))
        except ValueError as exc:
            raise cli.UsageError(f"--fault {spec}: {exc}") from None
        names.append(spec)
    bad = [n for n in names if _base(n) not in FAULT_NAMES]
    if bad:
        raise cli.UsageError(f"unknown fault(s) {bad}; expected some of {', '.join(FAULT_NAMES)}")
    if args.window_end < WINDOW[1] + 1:
        raise cli.UsageError(f"--window-end must be after the fault window (> {WINDOW[1]})")
    doc = run(["nominal", *names], args.seeds, args.out, args.processes, args.window_end, not args.no_progress,
              args.backend, args.address, args.lanes)  # fmt: skip
    print(markdown_table(doc["faults"], COLUMNS))
    print(f"\n{args.seeds} lives per fault, wall {doc['wall_s']:.0f} s; written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
