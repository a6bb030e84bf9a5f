"""``brake life``: run-to-failure experiments with the full HUMS pipeline (paper 4, Fig. 6-7).

Two modes: ``brake life one`` lands one brake from new to end of life and writes a JSON record, a
Fig. 6/7-style PNG and optionally a per-landing CSV (:mod:`train.lives`); ``brake life monte-carlo K``
runs seeds 0..K-1 of both profiles on all cores and reports the statistics, markdown + JSON
(:mod:`train.montecarlo`). ``--policy`` flies another controller in either mode.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from brake_env import cli
from brake_env.files import check_lock_free, jsonable, write_json
from brake_env.threads import configure_threads

from ..envs import ACTION_MODES
from ..lifetime_record import PROFILES
from ..lives import plot_lifetime, run_lifetime_with_hums, write_csv
from ..montecarlo import markdown_table, monte_carlo, policy_args
from ..policy_lifetime import run_policy_lifetime

DEFAULT_SEED = 0


MODES = {
    "one": "one brake life from new to end of life: a JSON record, a Fig. 6/7-style plot, a per-landing CSV",
    "monte-carlo": "K lives of each profile (or nominal against --fault) in parallel: statistics, markdown + JSON",
}
"""The modes of ``brake life`` and what each does."""

_ONE_ONLY = {"profile": "nominal", "seed": DEFAULT_SEED, "plot": None, "csv": None}
_MC_ONLY = {"monte_carlo": None, "lives": None, "resume": False, "overwrite": False, "markdown": None,
            "processes": None, "backend": "local", "address": None, "lanes": None}  # fmt: skip


def _add_one(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--profile", choices=PROFILES, default="nominal", help="brake degradation profile")
    cli.add_seed(ap, DEFAULT_SEED, help="seed of the brake life (an integer >= 0)")


def _add_life(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--json", type=cli.output_file, default=None, help="JSON record (or Monte Carlo results)")


def _add_one_files(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--plot", type=cli.output_file, default=None, help="PNG in the style of the paper's Fig. 6/7")
    ap.add_argument("--csv", type=cli.output_file, default=None, help="per-landing CSV")


def _add_fault(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--fault",
        action="append",
        default=None,
        metavar="NAME[:key=value,...]",
        help="a fault of brake_env.faults acting on the brake's wheel (repeat, or join with +, for several; "
        "@FILE.json for a profile file), e.g. pressure_bias:bias=1e5,onset_landing=41,end_landing=50; with "
        "a Monte Carlo: nominal lives against lives with the fault",
    )


def _add_mc(ap: argparse.ArgumentParser) -> None:
    ap.add_argument(
        "--lives",
        type=cli.output_file,
        default=None,
        help="Monte Carlo: JSON Lines log, one line per finished life (default: beside --json, else "
        "results/monte-carlo-K.lives.jsonl)",
    )
    ap.add_argument("--resume", action="store_true", help="Monte Carlo: continue the run in the --lives log")
    ap.add_argument("--overwrite", action="store_true", help="Monte Carlo: start the --lives log afresh")
    ap.add_argument("--markdown", type=cli.output_file, default=None, help="Monte Carlo markdown table")
    cli.add_processes(ap)
    cli.add_backend(ap)
    ap.add_argument(
        "--lanes",
        type=cli.positive_int,
        default=None,
        help="Monte Carlo: lives each worker flies at once in lockstep (default 16, with --policy 64; 1: one by "
        "one; same lives); with --policy an SB3 model predicts for them in one batch",
    )


def _add_detector_and_policy(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--window", type=cli.positive_int, default=None, help="window N (default: from the power analysis)")
    ap.add_argument("--alternative", choices=("two-sided", "less"), default="two-sided", help="Z-test alternative")
    ap.add_argument(
        "--policy",
        default="pid",
        help="pid (compiled fast path), pid-env, zero, full, random or an SB3 model .zip "
        "(through the env with HUMSWrapper)",
    )
    ap.add_argument(
        "--action-mode",
        choices=ACTION_MODES,
        default=None,
        help="with --policy: action mode (default: from the model's metadata; else direct)",
    )
    ap.add_argument(
        "--algo",
        default=None,
        help="SB3 algorithm of the --policy .zip, any case, '_' or '-' (sbx-sac: SBX's; default: from its metadata)",
    )
    ap.add_argument("--vecnormalize", type=Path, default=None, help="VecNormalize statistics of the --policy model")
    ap.add_argument(
        "--max-landings",
        type=cli.positive_int,
        default=1000,
        help="with --policy: stop a life after this many landings (a Monte Carlo counts such lives apart)",
    )
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser(mode: str = "one", prog: str | None = None) -> argparse.ArgumentParser:
    """The command line of ``brake life one`` or ``brake life monte-carlo``."""
    if mode not in MODES:
        raise ValueError(f"mode: {mode!r} is not one of {', '.join(MODES)}")
    ap = cli.parser(prog or f"brake life {mode}", MODES[mode] + ".\n\n" + (__doc__ or ""))
    if mode == "one":
        _add_one(ap)
        _add_life(ap)
        _add_one_files(ap)
        _add_fault(ap)
    else:
        ap.add_argument("monte_carlo", type=cli.positive_int, metavar="K", help="seeds 0..K-1 of each profile")
        _add_life(ap)
        _add_fault(ap)
        _add_mc(ap)
    _add_detector_and_policy(ap)
    return ap


def _with_defaults(args, defaults: dict):
    for k, v in defaults.items():
        if not hasattr(args, k):
            setattr(args, k, v)
    return _main(args)


def usage() -> str:
    """``brake life --help``: the modes."""
    rows = "\n".join(f"  {m:<12} {what}" for m, what in MODES.items())
    title = (__doc__ or "").split("\n\n")[0].replace("``", "")
    return (
        f"usage: brake life {{{','.join(MODES)}}} [options]\n\n{title}\n\n"
        f"modes:\n{rows}\n\n`brake life MODE --help` lists the options of a mode."
    )


def main(argv: list[str] | None = None) -> int:
    configure_threads()  # (a program sets the thread settings first, also for its --help)
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0 if argv else 2
    mode, rest = argv[0], argv[1:]
    if mode not in MODES:
        if mode.startswith("-"):
            print(usage(), file=sys.stderr)
        print(f"brake life: error: choose a mode, {' or '.join(MODES)} (got {mode!r})", file=sys.stderr)
        return 2
    defaults = _ONE_ONLY if mode == "monte-carlo" else _MC_ONLY
    return cli.run(build_parser(mode), lambda args: _with_defaults(args, defaults), rest)


def _main(args) -> int:
    from monitor import DetectorParams

    try:
        dparams = DetectorParams(alternative=args.alternative, window=args.window)
    except ValueError as exc:
        raise cli.UsageError(str(exc)) from None
    faults = None
    if args.fault:
        from brake_env.faults import parse_faults
        from brake_env.landing import BrakeCampaign

        if any(not f.strip() or not all(x.strip() for x in f.split("+")) for f in args.fault):
            raise cli.UsageError(
                f"--fault {'+'.join(args.fault)!r}: an empty fault spec; give NAME[:key=value,...] (brake faults "
                "--help lists the names), or leave --fault out for a nominal life"
            )
        try:
            faults = (
                parse_faults("+".join(args.fault))
                if not any(f.startswith("@") for f in args.fault)
                else parse_faults([x for f in args.fault for x in parse_faults(f).faults])
            )
            BrakeCampaign().check_faults(faults)  # (what the lives' physics cannot fly, e.g. extra_delay)
        except ValueError as exc:
            raise cli.UsageError(f"--fault: {exc}") from None
        if args.profile != "nominal" and any(f.name == "accelerated_wear" for f in faults.faults):
            raise cli.UsageError("--fault accelerated_wear is the faulty profile's fault: use --profile nominal")
    cli.check_backend_args(args)
    if faults is not None and args.policy != "pid":
        late = [f for f in faults.faults if f.onset_landing > args.max_landings]
        if late:
            raise cli.UsageError(
                f"--fault {late[0].label}: onset_landing {late[0].onset_landing} is after the lives' last landing "
                f"(--max-landings {args.max_landings}): the fault would never act"
            )
    given = getattr(args, "_given", set())
    if args.policy == "pid" and "max_landings" in given:
        raise cli.UsageError("--max-landings caps the lives of a --policy; the compiled PID flies to the end of life")
    if args.policy == "pid" and (args.action_mode not in (None, "direct") or args.algo or args.vecnormalize):
        raise cli.UsageError("--action-mode, --algo and --vecnormalize apply to --policy models only")
    if args.monte_carlo is not None:
        pol = None
        if args.policy != "pid":  # another controller: its lives through the env, predictions batched
            pol = policy_args(args.policy, args.action_mode, args.algo, args.vecnormalize, None, args.max_landings)
        if args.resume and args.overwrite:
            raise cli.UsageError("--resume and --overwrite exclude each other")
        log = args.lives
        if log is None:
            log = (
                args.json.with_suffix(".lives.jsonl")
                if args.json
                else Path(f"results/monte-carlo-{args.monte_carlo}.lives.jsonl")
            )
            log = cli.output_file(str(log))
        try:
            check_lock_free(log)  # (a run writing it: say so, before what its state would say)
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        if log.exists() and log.stat().st_size > 0 and not (args.resume or args.overwrite):
            raise cli.UsageError(f"{log} already holds a Monte Carlo log: --resume it, or pass --overwrite")
        if args.resume and not (log.exists() and log.stat().st_size > 0):
            raise cli.UsageError(f"--resume: {log} holds no Monte Carlo log to continue (drop --resume to start one)")
        try:
            mc = monte_carlo(
                args.monte_carlo,
                args.processes,
                progress=not args.no_progress,
                detector_params=dparams,
                log=log,
                resume=args.resume,
                faults=faults,
                backend=args.backend,
                address=args.address,
                lanes=args.lanes,
                policy=pol,
            )
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
        except cli.Interrupted as exc:
            again = cli.command(args, add=("--resume",), drop=("--overwrite",))
            outs = "".join(f"; {f} not written" for f in (args.json, args.markdown) if f)
            raise cli.Interrupted(f"{exc}{outs}; continue with: {again}") from None
        cli.publish(markdown_table(mc), mc, args.json, args.markdown)
        _warn_idle_faults(faults, [x for x in mc["lives"] if x.get("group", x.get("profile")) != "nominal"])
        return 0
    if args.policy != "pid":
        try:
            r = run_policy_lifetime(
                args.policy,
                args.profile,
                args.seed,
                args.action_mode,
                args.algo,
                args.max_landings,
                progress=not args.no_progress,
                detector_params=dparams,
                vecnormalize=args.vecnormalize,
                faults=faults,
            )
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
    else:
        try:
            r = run_lifetime_with_hums(
                args.profile, args.seed, progress=not args.no_progress, detector_params=dparams, faults=faults
            )
        except ValueError as exc:
            raise cli.UsageError(str(exc)) from None
    _warn_idle_faults(faults, [r])
    if args.json:
        write_json(args.json, r, indent=1)
    if args.csv:
        write_csv(r, args.csv)
    if args.plot:
        nominal = (
            r if args.profile == "nominal" else run_lifetime_with_hums("nominal", args.seed, detector_params=dparams)
        )
        plot_lifetime(r, args.plot, nominal)
    if r["life_landings"] is None or not r.get("worn_out", True):
        what = ", ".join(
            f"{w} {r[k]}"
            for w, k in (
                ("stopped", "landings_stopped"),
                ("locked", "landings_locked"),
                ("time limit", "landings_time_limit"),
            )
            if k in r
        )
        print(
            f"{args.policy}: brake not worn out after {r.get('landings_flown') or r['life_landings']} landings"
            + (f" ({what})" if what else "")
            + f"; first flag {r['first_flag']}, false alarms {r['false_alarms']}, "
            f"landings with a sensor fault {len(r.get('sensor_fault_landings') or [])}"
        )
        return 0
    keys = (
        "profile",
        "seed",
        "life_landings",
        "onset_landing",
        "window_n",
        "first_flag",
        "false_alarms",
        "detection_delay",
        "missed_after_first_flag",
        "rul_err_max",
        "mu_b_err_max",
        "tire_replacements",
        "lock_events",
        "elapsed_s",
    )
    extra = ("policy", "landings_locked", "landings_time_limit", "mean_stopping_distance_m")
    print(json.dumps(jsonable({k: r[k] for k in (*keys, *extra) if k in r})), file=sys.stdout)
    return 0


def _landings(record: dict) -> int | None:
    """The landings a life record flew (to its end of life, or to its cap)."""
    n = record.get("landings_flown") or record.get("life_landings")
    return int(n) if isinstance(n, (int, float)) else None


def _warn_idle_faults(faults, records: list[dict]) -> None:
    """One line on stderr for each ``--fault`` whose onset came after the end of every life flown:
    the lives ran without it (nominal), which the record alone would not say."""
    if faults is None:
        return
    flown = [n for n in map(_landings, records) if n is not None]
    if not flown:
        return
    for f in faults.faults:
        if f.onset_landing > max(flown):
            life = f"landing {flown[0]}" if len(flown) == 1 else f"at most {max(flown)} landings"
            print(
                f"warning: --fault {f.label}: onset_landing {f.onset_landing} is after the end of the life "
                f"({life}): the fault never acted",
                file=sys.stderr,
            )


if __name__ == "__main__":
    raise SystemExit(main())
