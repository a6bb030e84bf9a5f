"""Thread settings for numba's OpenMP layer, applied where the kit's programs start.

Importing ``brake_env`` sets nothing for the whole process. The kit's own command-line
programs (``brake train``, ``brake eval``, ``brake fuzz``, ...) call
:func:`configure_threads` first thing, through :func:`brake_env.cli.parser`. It sets
``OMP_WAIT_POLICY=PASSIVE`` unless the variable is already set: numba's OpenMP threads then sleep
between parallel regions instead of spinning (on a loaded 2-core machine, spinning threads cost
milliseconds per vector-env step).

A script of your own that runs the threaded vector env (``PARALLEL_MIN_ENVS`` sub-envs or more)
next to other work, PyTorch included, sets the variable itself **before any OpenMP runtime starts**
(numba's first parallel kernel, ``import torch``): ``OMP_WAIT_POLICY=PASSIVE python my_script.py``,
or call :func:`configure_threads` first in the script. ``OMP_WAIT_POLICY=ACTIVE`` suits dedicated
cores (see docs/speed.md).
"""

from __future__ import annotations

import os

DEFAULT_WAIT_POLICY = "PASSIVE"
"""What :func:`configure_threads` sets when ``OMP_WAIT_POLICY`` is unset."""


def configure_threads() -> str:
    """Set ``OMP_WAIT_POLICY`` to :data:`DEFAULT_WAIT_POLICY` unless already set; returns the policy.

    Call it before any OpenMP runtime starts: the runtime reads the variable once, when it loads
    (numba loads it at the first parallel kernel, PyTorch at import). Child processes inherit it.
    """
    return os.environ.setdefault("OMP_WAIT_POLICY", DEFAULT_WAIT_POLICY)


def spinning_threads() -> bool:
    """Whether OpenMP threads spin between parallel regions (``OMP_WAIT_POLICY=ACTIVE``), read now."""
    return os.environ.get("OMP_WAIT_POLICY", "").upper() == "ACTIVE"


__all__ = ["DEFAULT_WAIT_POLICY", "configure_threads", "spinning_threads"]
