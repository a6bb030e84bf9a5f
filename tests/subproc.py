"""Child processes of the tests: the interpreter's own ``bin/`` first on ``PATH``.

``/path/to/venv/bin/python -m pytest`` without activating the venv leaves its console scripts
(``brake``) off ``PATH``; a child that runs one (a documented bash block, a table's
command) must find the scripts of the interpreter that runs the tests.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping


def child_env(base: Mapping[str, str] | None = None, **extra: str) -> dict[str, str]:
    """``base`` (default ``os.environ``) plus ``extra``, with ``os.path.dirname(sys.executable)``
    first on ``PATH`` (once)."""
    env = dict(os.environ if base is None else base)
    env.update(extra)
    bindir = os.path.dirname(sys.executable)
    rest = [p for p in env.get("PATH", "").split(os.pathsep) if p and p != bindir]
    env["PATH"] = os.pathsep.join([bindir, *rest])
    return env
