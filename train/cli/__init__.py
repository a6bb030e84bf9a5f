"""``brake``: the kit's one program; ``brake COMMAND --help`` for a command's options.

Each command is a module of this package named after it (``brake train`` is
:mod:`train.cli.train`, each with ``build_parser()`` and ``main(argv)``), the maintainers' fits are
:mod:`train.fit` (``brake fit NAME``), the report printers :mod:`train.reports` (``brake report
NAME``). The programs import only the library below them (:mod:`train.training`,
:mod:`train.evaluation`, :mod:`train.lives`, :mod:`train.montecarlo`, :mod:`train.protocol`, ...),
never one another; this dispatcher imports a command only when it runs.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """A subcommand: ``module:function`` called with the remaining arguments, and a one-line summary."""

    target: str
    summary: str
    prefix: tuple[str, ...] = ()
    """Arguments put before the user's (``brake fit task`` is ``baselines.calibrate --task``)."""

    def run(self, argv: Sequence[str]) -> int:
        module, _, func = self.target.partition(":")
        return getattr(importlib.import_module(module), func or "main")([*self.prefix, *argv]) or 0


FIT: dict[str, Command] = {
    "calibrate": Command("baselines.calibrate", "the brake's wear calibration from PID lifetimes (--check verifies)"),
    "task": Command("baselines.calibrate", "the v1 task constants, brake_env/data/task.json (--check)", ("--task",)),
    "characterize": Command("train.fit.characterize", "the nominal wear model (GMM) from bench lifetimes (--check)"),
    "sensors": Command("train.fit.sensors", "the sensor validation's thresholds (--check)"),
    "prognostics": Command("train.fit.prognostics", "the health-state estimator's calibration (--check)"),
    "sequential": Command("train.fit.sequential", "the sequential (CUSUM) brake detector's calibration (--check)"),
    "adaptive": Command("train.fit.adaptive", "the peak-seeking anti-skid's settings on validation landings (--check)"),
    "models": Command("train.fit.models", "ship the benchmark's reference models into models/ (--check)"),
    "convergence": Command("baselines.convergence", "the kernels' time-step convergence study"),
}
"""``brake fit NAME``: the maintainers' fitting and regeneration scripts."""

REPORT: dict[str, Command] = {
    "benchmark": Command("train.reports.benchmark", "the headline table of finished brake benchmark runs"),
    "seeds": Command("train.reports.seeds", "training seeds side by side on the test split"),
    "rewards": Command("train.reports.rewards", "the reward's terms per landing, by runway family"),
    "quality": Command("train.reports.quality", "estimation quality over the 32-scenario pool"),
}
"""``brake report NAME``: the report printers."""

COMMANDS: dict[str, Command | dict[str, Command]] = {
    "train": Command("train.cli.train", "train an SB3 agent as the anti-skid controller, then evaluate it"),
    "eval": Command("train.cli.eval", "evaluate a controller (PID, SB3 model, ...) on the test scenarios"),
    "life": Command("train.cli.life", "brake lives with the HUMS: `life one` (one life), `life monte-carlo K`"),
    "benchmark": Command("train.cli.benchmark", "the RL benchmark protocol: seeds, test split, IQM CIs, lives"),
    "faults": Command("train.cli.faults", "every fault of the fault library over K lives, the monitor judged"),
    "sweep": Command("train.cli.sweep", "hyperparameter studies of an agent (Optuna TPE; --search random: Ray Tune)"),
    "speed": Command("train.cli.speed", "speed of the env, the vector env, the SB3 adapter and the fast paths"),
    "render": Command("train.cli.render", "one landing under a controller rendered to a PNG"),
    "dataset": Command("train.cli.dataset", "an offline-RL dataset (Minari) of a controller's landings"),
    "fuzz": Command("train.cli.fuzz", "fuzz the env and assert its invariants"),
    "fit": FIT,
    "report": REPORT,
}
"""Every command of ``brake``: a :class:`Command` or a group of them (``brake fit``, ``brake report``)."""


def usage(prog: str = "brake", table: dict | None = None) -> str:
    """The help text listing every command of ``table`` (default: all of ``brake``)."""
    table = COMMANDS if table is None else table
    lines = [f"usage: {prog} COMMAND [options]   ({prog} COMMAND --help: the options of a command)", ""]
    if prog == "brake":
        lines += ["Aircraft brake gym: train, evaluate, fly brake lives, benchmark, fit.", ""]
    lines.append("commands:")
    for name, cmd in table.items():
        if isinstance(cmd, dict):
            lines.append(f"  {name} NAME")
            lines += [f"    {sub:<14} {c.summary}" for sub, c in cmd.items()]
        else:
            lines.append(f"  {name:<16} {cmd.summary}")
    return "\n".join(lines)


def _dispatch(prog: str, table: dict, argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage(prog, table), file=sys.stdout if argv else sys.stderr)
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    cmd = table.get(name)
    if cmd is None:
        print(f"{prog}: error: unknown command {name!r} (choose from {', '.join(table)})", file=sys.stderr)
        return 2
    if isinstance(cmd, dict):
        return _dispatch(f"{prog} {name}", cmd, rest)
    return cmd.run(rest)


def main(argv: list[str] | None = None) -> int:
    """``brake COMMAND ...``: run one command of the kit (``brake --help`` lists them)."""
    from brake_env.threads import configure_threads

    configure_threads()  # (every program sets the thread settings first; the command sets them too)
    return _dispatch("brake", COMMANDS, list(sys.argv[1:] if argv is None else argv))
