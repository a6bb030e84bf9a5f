"""What every command-line tool shares: argument types that check user input at parse time, and
one way to end.

* A user error (a bad value, an output that cannot be written, a model that is not one) ends the
  tool with **one line on stderr and exit code 2**, before any long work starts.
* Ctrl-C ends it with one line saying what was kept and **exit code 130**, no traceback; tools
  that run long write their results as they go and can resume (``--resume``), and say how
  (:class:`Interrupted`); any other tool names the files it had written
  (:func:`brake_env.files.written`), or says that it wrote nothing.
* Every tool's ``main`` starts with :func:`parser`, which applies the kit's thread settings
  (:func:`brake_env.threads.configure_threads`) before any OpenMP runtime starts.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .files import atomic_write_text, check_writable, check_writable_dir, forget_written, write_json, written
from .threads import configure_threads


class UsageError(ValueError):
    """A user error found after parsing (reported like an argparse error: one line, exit 2)."""


class Interrupted(Exception):
    """Ctrl-C after the tool saved what it had; the message says where and how to resume."""


def _int_at_least(lo: int, what: str):
    def parse(text: str) -> int:
        try:
            v = int(text.replace("_", ""))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {v}")
        return v

    parse.__name__ = what
    parse.__doc__ = f"argparse type: an integer >= {lo}."
    return parse


nonneg_int = _int_at_least(0, "nonneg_int")
"""argparse type: an integer >= 0 (seeds)."""

positive_int = _int_at_least(1, "positive_int")
"""argparse type: an integer >= 1 (counts, processes, timesteps)."""


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (times, rates)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def output_file(text: str) -> Path:
    """argparse type: a file path that can be written (checked now, written at the end)."""
    try:
        return check_writable(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def output_dir(text: str) -> Path:
    """argparse type: a folder that exists or can be created, and is writable."""
    try:
        return check_writable_dir(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def scenario_list(text: str) -> str:
    """argparse type: a non-empty scenario selection that names known scenarios."""
    from .params import select_scenarios

    try:
        select_scenarios(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def fault_arg(text: str) -> str:
    """argparse type: one fault, ``NAME[:key=value,...]`` or ``@file.json`` (a profile file holding
    one), as its ``NAME:key=value,...`` text (:func:`brake_env.faults.fault_text`); checked now,
    also against the default physics (``extra_delay``'s delay line)."""
    from .faults import fault_text, parse_faults
    from .landing import BrakeCampaign

    try:
        spec = fault_text(text)
        BrakeCampaign().check_faults(parse_faults(spec))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return spec


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line on stderr (exit code 2)."""

    def error(self, message: str):
        import re

        message = re.sub(r"^argument ([^:\s]+): \1: ", r"argument \1: ", message)  # (a type's message naming it too)
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """argparse's help with every default shown once: not added where the help text already says
    its default, nor for a flag (``store_true``) or an unset (None) option."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if "default" in text.lower() or any(action.default is v for v in (None, False, True, argparse.SUPPRESS)):
            return text
        return super()._get_help_string(action)


def scenario_name(text: str) -> str:
    """argparse type: one known scenario name ``config/runway``."""
    from .params import get_scenario

    try:
        return get_scenario(text).name
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def parser(prog: str, doc: str | None) -> argparse.ArgumentParser:
    """An argument parser whose help shows every default and whose errors are one line.

    A program starts here: this also applies the kit's thread settings (``OMP_WAIT_POLICY``,
    :func:`brake_env.threads.configure_threads`), before any OpenMP runtime starts."""
    configure_threads()
    return OneLineParser(
        prog=prog,
        description=(doc or "").split("\n\n")[0].replace("``", ""),
        formatter_class=HelpFormatter,
    )


def add_seed(ap: argparse.ArgumentParser, default: int = 0, help: str = "random seed (an integer >= 0)") -> None:
    ap.add_argument("--seed", type=nonneg_int, default=default, help=help)


def add_processes(ap: argparse.ArgumentParser, default: int | None = None) -> None:
    ap.add_argument(
        "--processes",
        type=positive_int,
        default=default,
        help="worker processes (an integer >= 1; default: all cores)" if default is None else "worker processes",
    )


def add_backend(ap: argparse.ArgumentParser) -> None:
    """``--backend local|ray`` and ``--address`` (where a run's independent tasks go; ``train.backends``)."""
    ap.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local processes, or Ray tasks on a cluster (pip install 'aircraft-brake-gym[ray]')",
    )
    ap.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster (auto, HOST:6379 from a node, ray://HOST:10001 from outside; "
        "default: a local Ray instance of --processes CPUs)",
    )


def check_backend_args(args) -> None:
    """``UsageError`` for ``--address`` without ``--backend ray``, or ``--backend ray`` without Ray."""
    if getattr(args, "address", None) is not None and args.backend != "ray":
        raise UsageError("--address needs --backend ray")
    if getattr(args, "backend", None) == "ray":
        require_extra("ray", "--backend ray")


EXTRAS: dict[str, tuple[str, ...]] = {
    "benchmark": ("rliable", "arch", "pandas"),
    "dataset": ("minari", "pyarrow"),
    "tune": ("optuna",),
    "ray": ("ray", "ray.tune"),
    "onnx": ("onnxruntime",),
    "sbx": ("sbx",),
    "video": ("imageio_ffmpeg",),
    "tensorboard": ("tensorboard",),
    "wandb": ("wandb",),
    "progress": ("tqdm", "rich"),
    "contrib": ("sb3_contrib",),
}
"""What each optional feature imports (:func:`require_extra`), and the extra of ``pyproject.toml``
that installs it (:data:`EXTRA_OF`)."""

EXTRA_OF = {"video": "train", "tensorboard": "train", "wandb": "train", "progress": "train", "contrib": "train"}
"""The ``pip install 'aircraft-brake-gym[EXTRA]'`` extra of a feature of :data:`EXTRAS` (default: its own name)."""


def missing_extra(feature: str) -> str | None:
    """The first module of ``feature`` (:data:`EXTRAS`) that does not import here, else None."""
    import importlib

    for mod in EXTRAS[feature]:
        try:
            importlib.import_module(mod)
        except Exception:  # (ImportError, or a package that is there but broken: rliable under pandas 3)
            return mod
    return None


def exit_unless_extra(feature: str, prog: str) -> None:
    """For a script (``examples/*.py``): one line on stderr and exit code 2 unless ``feature``'s
    modules import (:func:`require_extra`'s check, before any work)."""
    try:
        require_extra(feature, prog)
    except UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None


def require_extra(feature: str, what: str) -> None:
    """:class:`UsageError` naming the extra to install unless ``feature``'s modules import: every
    command calls it for what it is about to use, before any work."""
    mod = missing_extra(feature)
    if mod is not None:
        extra = EXTRA_OF.get(feature, feature)
        raise UsageError(f"{what} needs {mod} (the {extra} extra): pip install 'aircraft-brake-gym[{extra}]'")


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[tuple[str, str, Any]]) -> str:
    """The one markdown table writer of the kit: ``columns`` are (key, header, format), the format a
    format spec (``".1f"``), a function of the value, or ``""`` (``str``); None prints empty, bools yes/no,
    a non-finite number :data:`UNDEFINED` (:func:`format_number`)."""
    head = "| " + " | ".join(h for _, h, _ in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_cell(r.get(k), f) for k, _, f in columns) + " |" for r in rows]
    return "\n".join([head, sep, *body])


UNDEFINED = "-"
"""What every table of the kit (markdown and CSV) prints for an undefined number (NaN, inf)."""


def undefined(v: Any) -> bool:
    """Whether ``v`` is a number that is not finite (NaN, +-inf: a mean of nothing, a ratio to 0)."""
    if isinstance(v, (bool, int, str)) or v is None:
        return False
    try:
        return not math.isfinite(v)
    except (TypeError, ValueError):
        return False


def format_number(v: Any, fmt: Any = "") -> str:
    """The one number formatter of the kit's tables: :data:`UNDEFINED` for a non-finite number, else
    ``fmt`` (a format spec such as ``".3f"``, a function of the value, or ``""``: ``str``)."""
    if undefined(v):
        return UNDEFINED
    if callable(fmt):
        return fmt(v)
    return format(v, fmt) if fmt else str(v)


def csv_value(v: Any) -> Any:
    """A CSV cell: :data:`UNDEFINED` for a non-finite number, anything else as the csv module writes it."""
    return UNDEFINED if undefined(v) else v


def _cell(v: Any, f: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format_number(v, f)


def publish(table: str, data: Any, json_path: Path | None, markdown_path: Path | None, indent: int = 1) -> None:
    """Print a result table and write the data as JSON and the table as markdown (atomically)."""
    print(table)
    if json_path:
        write_json(json_path, data, indent=indent)
    if markdown_path:
        atomic_write_text(markdown_path, table + "\n")


def given_options(ap: argparse.ArgumentParser, argv: Sequence[str] | None) -> set[str]:
    """The ``dest`` of every option the command line ``argv`` (default ``sys.argv[1:]``) actually
    gives, whatever its value (an option left at its default is not given)."""
    import contextlib
    import io

    saved = [(a, a.default) for a in ap._actions]
    try:
        for a, _ in saved:
            a.default = argparse.SUPPRESS
        with contextlib.redirect_stderr(io.StringIO()):  # (it parsed once already: no error to show)
            ns, _ = ap.parse_known_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit:  # pragma: no cover - a parser that needs its defaults to parse
        return set()
    finally:
        for a, d in saved:
            a.default = d
    return set(vars(ns))


def command(args: argparse.Namespace, add: Sequence[str] = (), drop: Sequence[str] = ()) -> str:
    """The command line that ran (from :func:`run`), without the flags ``drop`` (options without a
    value) and with ``add`` appended (if not there yet): the command to print as a resume hint."""
    argv = [a for a in getattr(args, "_argv", []) if a not in drop]
    argv += [a for a in add if a not in argv]
    prog = getattr(args, "_prog", "")  # (a command of one program, ``brake life one``, is not one word)
    return " ".join([*prog.split(), shlex.join(argv)]).strip()


def _kept(what: str = "the interrupt") -> str:
    files = written()
    head = "interrupted" if what == "the interrupt" else "the work stopped"
    if not files:
        return f"{head} (nothing was written)"
    shown = ", ".join(files[:6]) + (f" and {len(files) - 6} more" if len(files) > 6 else "")
    return f"{head}; written before {what}: {shown} (nothing else)"


def _os_error(exc: OSError) -> str:
    """One line for an ``OSError``: what failed and on which path."""
    text = str(exc) if exc.filename is None else f"{exc.strerror or exc}: {exc.filename}"
    return " ".join(text.split())


def distinct_outputs(ap: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """:class:`UsageError` if two output-file options (``type=output_file``) name the same file:
    the second written would replace the first (``--json X --csv X``)."""
    seen: dict[Path, str] = {}
    for action in ap._actions:  # (argparse keeps no public list of them)
        path = getattr(args, action.dest, None) if action.type is output_file else None
        if not isinstance(path, Path):
            continue
        flag = action.option_strings[-1] if action.option_strings else action.dest
        key = path.resolve()
        if key in seen:
            raise UsageError(f"{seen[key]} and {flag} name the same file {path}: give each its own")
        seen[key] = flag


def run(ap: argparse.ArgumentParser, body: Callable[[argparse.Namespace], int], argv: list[str] | None) -> int:
    """Parse ``argv`` and run ``body``; user errors exit 2 with one line, Ctrl-C exits 130 with one
    line: an :class:`Interrupted`'s (what the tool kept and how to resume), else the files written
    so far (:func:`brake_env.files.written`). ``body`` sees the command line as ``args._argv``
    and ``args._prog`` (:func:`command`), and the options it gives as ``args._given``
    (:func:`given_options`)."""
    args = ap.parse_args(argv)
    args._argv = list(sys.argv[1:] if argv is None else argv)
    args._prog = ap.prog
    args._given = given_options(ap, args._argv)
    forget_written()
    try:
        distinct_outputs(ap, args)
        return body(args)
    except UsageError as exc:
        ap.error(str(exc))
    except OSError as exc:  # an output that failed after the checks (a full disk, a folder gone read-only)
        print(f"{ap.prog}: error: {_os_error(exc)}; {_kept('the error')}", file=sys.stderr)
        return 2
    except Interrupted as exc:
        print(f"{ap.prog}: interrupted: {exc}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(f"{ap.prog}: {_kept()}", file=sys.stderr)
        return 130
    return 0  # unreachable: ap.error exits
