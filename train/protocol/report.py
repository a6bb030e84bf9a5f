"""What a benchmark run prints and draws: the summary and per-wear tables, the CI format, the
figures (the kit's and rliable's)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from brake_env import cli

from ..outputs import markdown_table, write_figures
from .stats import METRICS, _metric, _rliable, score_matrix


def _selected_note(doc: dict) -> str:
    """The summary's words on which model of each seed was judged."""
    sel = doc.get("selected")
    if sel is None:
        return ""
    best = sum("/best/" in str(p["policy"]).replace("\\", "/") for p in doc["per_seed"])
    if sel == "best":
        return f"; judged: each seed's validation-selected checkpoint (best/; {best} of {len(doc['per_seed'])} seeds)"
    return "; judged: each seed's final model"


def summary_markdown(doc: dict) -> str:
    """The aggregate, improvement, family and lifetime tables as markdown."""
    same = {"iqm": 1.0, "ci_low": 1.0, "ci_high": 1.0, "mean": 1.0, "mean_ci_low": 1.0, "mean_ci_high": 1.0}
    agg = []
    for n, v in doc["aggregate"].items():
        p = doc["pid_aggregate"].get(n, same)
        agg.append(
            {
                "metric": n,
                "agent": format_ci(v),
                "agent_mean": format_ci(v, "mean"),
                "pid": format_ci(p),
                "pid_mean": format_ci(p, "mean"),
            }
        )
    parts = [
        f"**{doc['agent']}**: {len(doc['seeds'])} seeds x {doc['episodes']} episode(s) x {len(doc['scenarios'])} "
        f"test scenarios x brake wear {doc['wear']}; IQM and mean over (seed, scenario) [95 % stratified "
        "bootstrap CI]" + _selected_note(doc),
        "",
        markdown_table(
            agg,
            [
                ("metric", "metric", ""),
                ("agent", "agent IQM", ""),
                ("agent_mean", "agent mean", ""),
                ("pid", "PID IQM", ""),
                ("pid_mean", "PID mean", ""),
            ],
        ),  # fmt: skip
    ]
    if doc["probability_of_improvement_over_pid"]:
        rows = [
            {"metric": k, "p": format_ci({"iqm": v["p"], **v})}
            for k, v in doc["probability_of_improvement_over_pid"].items()
        ]
        parts += ["", markdown_table(rows, [("metric", "P(agent better than PID)", ""), ("p", "P [95 % CI]", "")])]
    if doc.get("by_wear"):
        parts += ["", wear_table(doc)]
    if "seeds_all_stopped_no_lock" in doc:
        clean = doc["seeds_all_stopped_no_lock"]
        parts += ["", f"Seeds with every test landing stopped and no lock: {len(clean)} of {len(doc['seeds'])} {clean}"]
    fam_cols = [("family", "runway family", "")] + [(n, n.replace("_", " "), ".3f") for n in METRICS]
    fams = [{**r, **{n: float("nan") if r.get(n) is None else r[n] for n in METRICS}} for r in doc["families"]]
    parts += ["", markdown_table(fams, fam_cols)]  # (undefined: NaN here, null in a reread benchmark.json)
    if doc["lifetimes"]:
        cols = [(k, k.replace("_", " "), "") for k in doc["lifetimes"][0]]
        parts += ["", markdown_table(doc["lifetimes"], cols)]
    return "\n".join(parts)


WEAR_COLUMNS = [
    ("agent", "agent", ""),
    ("wear", "brake wear", ""),
    ("stop", "stop rate (mean)", ""),
    ("lock", "lock rate (mean)", ""),
    ("dist", "distance / PID (IQM)", ""),
    ("brake", "brake wear / PID (IQM)", ""),
    ("tire", "tire wear / PID (IQM)", ""),
    ("ret", "return (mean)", ""),
]


def wear_rows(doc: dict) -> list[dict]:
    """One row per evaluation brake wear (new, mid-life, worn) of a benchmark document."""
    rows = []
    for w, a in doc.get("by_wear", {}).items():
        rows.append(
            {
                "agent": doc["agent"],
                "wear": w,
                "stop": format_ci(a["stop_rate"], "mean", ".3f"),
                "lock": format_ci(a["lock_rate"], "mean", ".3f"),
                "dist": format_ci(a["stopping_distance_m_vs_pid"], "iqm", ".3f"),
                "brake": format_ci(a["brake_life_used_pct_vs_pid"], "iqm", ".3f"),
                "tire": format_ci(a["tire_life_used_pct_vs_pid"], "iqm", ".3f"),
                "ret": format_ci(a["return"], "mean", ".3f"),
            }
        )
    return rows


def wear_table(*docs: dict) -> str:
    """The per-wear rows of one or more benchmark documents as one markdown table."""
    return markdown_table([r for d in docs for r in wear_rows(d)], WEAR_COLUMNS)


def format_ci(v: dict | None, which: str = "iqm", fmt: str = ".4g") -> str:
    """``"point [low, high]"`` of an aggregate (``which``: ``"iqm"`` or ``"mean"``); ``-`` if undefined."""
    lo, hi = ("ci_low", "ci_high") if which == "iqm" else (f"{which}_ci_low", f"{which}_ci_high")
    if v is None or v.get(which) is None or cli.undefined(v[which]):  # (JSON null: NaN written out)
        return cli.UNDEFINED

    def num(x) -> str:
        return cli.UNDEFINED if x is None else cli.format_number(x, fmt)

    return f"{num(v[which])} [{num(v.get(lo))}, {num(v.get(hi))}]"


def plot_benchmark(doc: dict, records: list[dict], pid_records: list[dict], out: Path, reps: int = 2000) -> None:
    """The figures of the module docstring (``pareto.png``, ``families.png``, ``aggregates.png``,
    ``profile.png``, ``improvement.png``), each written atomically."""
    write_figures(out, _figures(doc, records, pid_records, reps))


RETURN_MAX = 1.0
"""The most a landing's return can be (the progress term sums to ~1; every other term is <= 0):
the target of the optimality gap in ``aggregates.png``."""


_PI_LABELS = {
    "return": "higher return",
    "brake_life_used_pct": "less brake wear",
    "tire_life_used_pct": "less tire wear",
    "brake_plus_tire_life_used_pct": "less brake + tire wear",
}


def _seeded(fn, *args, **kwargs):
    """``fn(...)`` with NumPy's global generator seeded with 0, and restored after: rliable 1.2's
    bootstraps draw from it whatever ``random_state`` says (see :func:`_quiet_estimates`)."""
    import warnings

    state = np.random.get_state()
    np.random.seed(0)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            return fn(*args, **kwargs)
    finally:
        np.random.set_state(state)


def _rliable_figures(doc: dict, records: list[dict], pid_records: list[dict], reps: int) -> dict[str, Any]:
    """rliable's figures of the per-(seed, scenario) return, the agent beside the reference PID, each
    with 95 % stratified bootstrap CIs: ``aggregates.png`` (IQM, mean, median, optimality gap to
    :data:`RETURN_MAX`; ``plot_utils.plot_interval_estimates``), ``profile.png`` (performance
    profiles with CI bands; ``library.create_performance_profile`` +
    ``plot_utils.plot_performance_profiles``) and, for an agent other than the PID,
    ``improvement.png`` (the probability of improvement over the PID of the return and of the
    brake and tire life used, from ``benchmark.json``; ``plot_utils.plot_probability_of_improvement``)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rliable's imports (arch, seaborn) warn about their own deps
        from rliable import plot_utils

    rly, metrics = _rliable()
    seeds, scs = doc["seeds"], doc["scenarios"]
    agent, pid = str(doc["agent"]), "reference PID"
    if agent == "pid":
        scores = {pid: score_matrix(pid_records, seeds, "return", scs)}
    else:
        scores = {
            agent: score_matrix(records, seeds, "return", scs),
            pid: score_matrix(pid_records, seeds, "return", scs),
        }
    figs: dict[str, Any] = {}

    def four(x):
        return np.array([
            metrics.aggregate_iqm(x), metrics.aggregate_mean(x), metrics.aggregate_median(x),
            metrics.aggregate_optimality_gap(x, RETURN_MAX),
        ])  # fmt: skip

    point, interval = _seeded(rly.get_interval_estimates, scores, four, reps=reps)
    fig, _ = plot_utils.plot_interval_estimates(
        point, interval, ["IQM", "Mean", "Median", "Optimality gap"], algorithms=list(scores),
        xlabel="return of a landing (mean over episodes and wears)", subfigure_width=3.6, row_height=0.9,
        xlabel_y_coordinate=-0.45, max_ticks=3,
    )  # fmt: skip
    fig.suptitle(f"{len(seeds)} seeds x {len(scs)} scenarios, 95 % stratified bootstrap CIs", y=1.12)
    figs["aggregates.png"] = fig

    lo, hi = min(float(np.min(m)) for m in scores.values()), max(float(np.max(m)) for m in scores.values())
    taus = np.linspace(lo - 0.05 * (hi - lo + 1e-9), hi + 0.05 * (hi - lo + 1e-9), 101)
    profiles, cis = _seeded(rly.create_performance_profile, scores, taus, reps=reps)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_performance_profiles(
        profiles, taus, performance_profile_cis=cis, ax=ax, xlabel=r"return of a landing ($\tau$)",
        ylabel=r"fraction of (seed, scenario) with return $> \tau$", labelsize="large", ticklabelsize="large",
    )  # fmt: skip
    ax.legend(ax.get_lines()[: len(scores)], list(scores), loc="lower left")
    figs["profile.png"] = fig

    improvement = doc.get("probability_of_improvement_over_pid") or {}
    shown = {k: v for k, v in improvement.items() if np.isfinite(v["p"])}
    if shown:
        sep = "\x1f"  # (a separator no agent name holds)
        label = {k: f"{agent}: {_PI_LABELS.get(k, k)}{sep}{pid}" for k in shown}
        probs = {label[k]: v["p"] for k, v in shown.items()}
        ivals = {label[k]: np.array([v["ci_low"], v["ci_high"]]) for k, v in shown.items()}
        fig, ax = plt.subplots(figsize=(7, 0.8 + 0.7 * len(probs)))
        plot_utils.plot_probability_of_improvement(
            probs, ivals, pair_separator=sep, ax=ax, xlabel="P(agent better than the PID)", left_ylabel="",
            right_ylabel="", ticklabelsize="medium",
        )  # fmt: skip
        figs["improvement.png"] = fig
    return figs


def _figures(doc: dict, records: list[dict], pid_records: list[dict], reps: int = 2000) -> dict[str, bytes]:
    """The PNG files of :func:`plot_benchmark` (by name), drawn headless (Agg)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pngs: dict[str, bytes] = {}

    def save(fig, name, **kw):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, **kw)
        plt.close(fig)
        pngs[name] = buf.getvalue()

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for label, rs, marker in ((doc["agent"], records, "o"), ("reference PID", pid_records, "s")):
        for s in doc["seeds"]:
            sr = [r for r in rs if r["seed"] == s]
            x = _metric(sr, "brake_life_used_pct") + _metric(sr, "tire_life_used_pct")
            ax.scatter(
                x, _metric(sr, "stopping_distance_m"), marker=marker, label=label if s == doc["seeds"][0] else None
            )
    ax.set_xlabel("brake + tire life used per landing [%]")
    ax.set_ylabel("mean stopping distance of stopped landings [m]")
    ax.set_title("one point per seed")
    ax.legend()
    save(fig, "pareto.png")

    fams = [r["family"] for r in doc["families"]]
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for a, name in zip(axes, ("stop_rate", "stopping_distance_m", "tire_life_used_pct"), strict=True):
        a.bar(range(len(fams)), [r[name] for r in doc["families"]])
        a.set_xticks(range(len(fams)), fams, rotation=60, ha="right", fontsize=7)
        a.set_title(name)
    fig.tight_layout()
    save(fig, "families.png")

    for name, fig in _rliable_figures(doc, records, pid_records, reps).items():
        save(fig, name, bbox_inches="tight")  # (rliable's layouts place labels outside the axes)
    return pngs
