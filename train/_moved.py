"""The modules of ``train/`` before it was sorted by role, kept for one release (removed in 0.5).

Each old module (``train.lifetime``, ``train.evaluate``, ``python -m train.quality``, ...) is a
few lines that call :func:`moved`: importing it warns (``DeprecationWarning``), its names come
from the modules that now hold them, and its ``main`` prints a one-line notice and runs the
command that replaced it."""

from __future__ import annotations

import importlib
import sys
import warnings
from collections.abc import Callable
from typing import Any

REMOVED_IN = "0.5"


def _resolve(target: str) -> Callable[..., Any]:
    module, _, func = target.partition(":")
    return getattr(importlib.import_module(module), func or "main")


def moved(old: str, modules: tuple[str, ...], main: str, command: str) -> tuple[Callable[[str], Any], Callable]:
    """The ``__getattr__`` and ``main`` of the deprecated module ``old``: its names come from
    ``modules`` (in order), ``main`` (``module:function``) runs ``command`` after a notice."""
    if sys._getframe(1).f_globals.get("__name__") != "__main__":  # (run as a program: the notice says it)
        warnings.warn(
            f"{old} is deprecated and will be removed in {REMOVED_IN}: import {' or '.join(modules)}",
            DeprecationWarning,
            stacklevel=3,
        )

    def __getattr__(name: str) -> Any:
        for m in modules:
            mod = importlib.import_module(m)
            if hasattr(mod, name):
                return getattr(mod, name)
        raise AttributeError(f"module {old!r} has no attribute {name!r} (it moved: see {', '.join(modules)})")

    def run(argv: list[str] | None = None) -> int:
        print(f"{old} is deprecated and will be removed in {REMOVED_IN}: use `{command}`", file=sys.stderr)
        return _resolve(main)(argv)

    return __getattr__, run
