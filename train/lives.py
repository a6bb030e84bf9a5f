"""One brake life under the HUMS pipeline, landing by landing (paper 4, Fig. 6-7): the record, its CSV and plot.

One brake is landed from new to end of life on a random sequence of the 32-scenario pool with the
reference PID (compiled fast path); after every landing the HUMS pipeline
(:class:`monitor.HUMSPipeline`) processes the landing's *measured* sensor trace. The command is
``brake life one``; Monte Carlo over many lives is :mod:`train.montecarlo`.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli
from brake_env.files import atomic_open

from .lifetime_record import PROFILES, RECORD_KEYS, append_landing, fault_onset, finish_record, new_record


class HumsLife:
    """The HUMS record of one brake life, built landing by landing (:meth:`add`, then :meth:`finish`).

    Arguments as :func:`run_lifetime_with_hums`; the landings come from any flight of the life's
    seed: :func:`baselines.lifetime.iter_lifetime` or the lockstep lives of :mod:`baselines.lockstep`.
    """

    def __init__(self, profile: str, seed: int, detector_params=None, pipeline=None, faults=None):
        from brake_env.faults import parse_faults
        from brake_env.wear import profile as get_profile
        from monitor import HUMSPipeline

        if profile not in PROFILES:
            raise ValueError(f"profile must be one of {PROFILES}, got {profile!r}")
        self.faults = parse_faults(faults)
        get_profile(profile)
        self.profile, self.seed = profile, seed
        self.pipe = pipeline or HUMSPipeline(detector_params=detector_params)
        self.pipe.reset()
        self.rec = new_record()
        self.t0 = time.perf_counter()

    def add(self, summ: dict[str, Any], res) -> None:
        """One landing: its summary and :class:`~baselines.fastpath.LandingResult` (with the trace)."""
        from baselines.fastpath import T_PM, T_TB
        from brake_env.params import get_scenario
        from monitor.observer import bench_mu_b_mean

        pipe = self.pipe
        rep = pipe.process(res, get_scenario(summ["scenario"]))  # (with the commanded current)
        kb = pipe.model.brake.torque_gain
        mu_true = bench_mu_b_mean(res.trace[:, T_TB], res.trace[:, T_PM], kb, pipe.observer.params)
        append_landing(self.rec, summ, rep.to_dict(), mu_true)

    def finish(self, worn: bool = True) -> dict[str, Any]:
        """The life's JSON record (``worn``: whether the brake reached its end of life)."""
        fs = self.faults
        out = finish_record(
            self.rec, self.profile, self.seed, fault_onset(self.profile, fs), self.pipe.detector, self.t0
        )
        out["faults"], out["fault_names"], out["worn_out"] = fs.spec, fs.names(), worn
        return out


def run_lifetime_with_hums(
    profile: str,
    seed: int,
    progress: bool = False,
    detector_params=None,
    pipeline=None,
    faults=None,
    max_landings: int | None = None,
) -> dict[str, Any]:
    """One brake life of ``profile`` with seed ``seed`` and the HUMS pipeline; returns the JSON record.

    Per-landing lists (index i = landing i + 1): ``rul_true``, ``rul_est``, ``z``
    (NaN -> null in JSON until the window is full), ``mu_b_true`` (the bench
    statistic with the true torque), ``mu_b_est``, ``c_e_est``, ``c_e_true`` (J),
    ``component``, ``flag``, ``tested`` (the pair entered the anomaly window), ``scenario``.
    The mu_b error statistics use the tested landings only. ``faults``: a :mod:`brake_env.faults`
    spec acting on the brake's wheel (``faults``/``fault_names`` in the record; ``onset_landing``
    the landing before the earliest fault's onset). ``max_landings``: stop there (the record then
    covers those landings only; ``worn_out`` says whether the life ended).
    """
    from baselines.lifetime import iter_lifetime

    life = HumsLife(profile, seed, detector_params, pipeline, faults)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=303 if profile == "nominal" else 154, desc=f"{profile} seed {seed}", unit="landing")
    worn = True
    for k, (summ, res) in enumerate(iter_lifetime(profile, seed, record=True, faults=life.faults)):
        if max_landings is not None and k >= max_landings:
            worn = False
            break
        life.add(summ, res)
        worn = bool(summ["end_of_life"])  # (False after MAX_LANDINGS landings of a brake not worn out)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return life.finish(worn)


def run_lives_with_hums(
    lives: list[tuple],
    lanes: int | None = None,
    detector_params=None,
    max_landings: int | None = None,
    pipeline=None,
) -> Iterator[tuple[int, dict[str, Any]]]:
    """Brake lives ``(profile, seed, faults)`` or ``(profile, seed, faults, max_landings)`` with the
    HUMS, flown ``lanes`` at a time in lockstep (:func:`baselines.lockstep.iter_lives`); yields
    ``(index, record)`` as each life ends. Every record is that of
    ``run_lifetime_with_hums(profile, seed, faults=faults, max_landings=...)`` (its ``elapsed_s``
    aside: the wall time since the life's first landing, shared with the other lanes).
    ``pipeline``: the monitor of every life (a deep copy each; default
    ``HUMSPipeline(detector_params=detector_params)``)."""
    import copy

    from baselines.lockstep import DEFAULT_LANES, Life, iter_lives
    from brake_env.faults import parse_faults
    from monitor import HUMSPipeline

    template = pipeline or HUMSPipeline(detector_params=detector_params)  # (a fresh one per life: its deep copy)
    template.reset()
    specs = []
    for x in lives:
        if len(x) not in (3, 4) or x[0] not in PROFILES:
            raise ValueError(f"a life is (profile, seed, faults[, max_landings]) with profile in {PROFILES}, got {x!r}")
        specs.append(Life(x[0], x[1], parse_faults(x[2]), max_landings=x[3] if len(x) == 4 else None))
    hums: dict[int, HumsLife] = {}

    def life(j: int) -> HumsLife:
        if j not in hums:  # created at the life's first landing: the pipelines of running lives only
            hums[j] = HumsLife(
                specs[j].profile, specs[j].seed, pipeline=copy.deepcopy(template), faults=specs[j].faults
            )
        return hums[j]

    for j, summ, res in iter_lives(specs, lanes=lanes or DEFAULT_LANES, max_landings=max_landings):
        if summ is None:  # the life ended: res is its brake
            yield j, life(j).finish(bool(res.worn_out))
            del hums[j]
            continue
        life(j).add(summ, res)


def write_csv(r: dict[str, Any], path: Path) -> None:
    """The per-landing lists of a lifetime record as CSV (atomically)."""
    cols = RECORD_KEYS
    with atomic_open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["landing", *cols])
        for i in range(len(r["flag"])):
            w.writerow([i + 1, *(cli.csv_value(r[c][i]) for c in cols)])


PLOT_DPI = 90
"""The resolution of :func:`plot_lifetime`'s PNG, dots per inch."""


@contextmanager
def rc_file_style() -> Iterator[None]:
    """Within the block, matplotlib's settings as its rc file (``matplotlibrc``) gives them, not as
    an imported library changed them at run time: ProgPy (:mod:`monitor.prognostics`) sets
    ``font.size`` 14, ``axes.labelsize`` x-large, ... on import, which pushes the titles of the
    kit's figures, laid out for matplotlib's sizes, past the figure's edge."""
    import matplotlib

    with matplotlib.rc_context():
        matplotlib.rc_file_defaults()
        yield


def plot_lifetime(r: dict[str, Any], path: Path, nominal: dict[str, Any] | None = None) -> None:
    """Fig. 6 / Fig. 7 style (:func:`lifetime_figure`) as a PNG at ``path``, written atomically."""
    with rc_file_style():
        fig = lifetime_figure(r, nominal)
        with atomic_open(path, "wb") as f:
            fig.savefig(f, dpi=PLOT_DPI, format="png")


def lifetime_figure(r: dict[str, Any], nominal: dict[str, Any] | None = None):
    """The :class:`matplotlib.figure.Figure` of :func:`plot_lifetime`: top true vs estimated RUL (nominal
    overlaid), bottom Z with threshold; its title on two lines, laid out to stay inside the figure
    (drawn with the settings of :func:`rc_file_style`)."""
    with rc_file_style():
        return _lifetime_figure(r, nominal)


def _lifetime_figure(r: dict[str, Any], nominal: dict[str, Any] | None):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 6), dpi=PLOT_DPI)
    FigureCanvasAgg(fig)  # (its own Agg canvas: pyplot's backend is left as it is, nothing to close)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    n = len(r["flag"])
    x = np.arange(1, n + 1)
    if nominal is not None and nominal is not r:
        xn = np.arange(1, len(nominal["flag"]) + 1)
        a1.plot(xn, 100 * np.asarray(nominal["rul_true"]), color="0.6", lw=1.2, label="nominal: simulated")
        a1.plot(xn, 100 * np.asarray(nominal["rul_est"]), color="0.6", lw=1.0, ls="--", label="nominal: estimated")
    a1.plot(x, 100 * np.asarray(r["rul_true"]), color="C0", lw=1.5, label=f"{r['profile']}: simulated")
    a1.plot(
        x,
        100 * np.asarray(r["rul_est"]),
        color="C1",
        lw=1.2,
        ls="--",
        label=f"{r['profile']}: estimated by the monitor",
    )
    a1.set_ylabel("RUL [%]")
    a1.set_ylim(-2, 102)
    a1.legend(loc="upper right", fontsize=8)
    life = f"{n} landings" if r["life_landings"] is not None else f"{n} landings, not worn out"
    a1.set_title(f"{r['profile']} brake, seed {r['seed']}: {life}\nwindow N = {r['window_n']}, alpha = {r['alpha']:g}")
    z = np.array([np.nan if v is None else v for v in r["z"]], float)
    flag = np.asarray(r["flag"], bool)
    a2.plot(x, z, color="C0", lw=0.8, marker=".", ms=3, label="Z-score")
    a2.plot(x[flag], z[flag], "r.", ms=5, label="flagged")
    zc = r["z_critical"]
    a2.axhline(-zc, color="k", ls="--", lw=1, label=f"threshold ±{zc:.2f}")
    if r["alternative"] == "two-sided":
        a2.axhline(zc, color="k", ls="--", lw=1)
    if r["onset_landing"] is not None:
        for a in (a1, a2):
            a.axvline(r["onset_landing"], color="C3", ls=":", lw=1)
        a2.text(
            r["onset_landing"] + 1, np.nanmin(z) if np.isfinite(z).any() else 0, "fault onset", color="C3", fontsize=8
        )
    a2.set_xlabel("landing")
    a2.set_ylabel("Z")
    a2.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    return fig
