"""Test resources one test at a time across pytest-xdist's workers.

A local Ray instance is one per machine at a time in the suite: two workers each starting one
(``tests/test_ray.py``'s instance, a documented ``--backend ray`` block, ``brake speed --quick``'s
Ray row) on the 2 cores made a worker crash while the other's instance ran.
"""

from __future__ import annotations

import contextlib
import fcntl
import tempfile
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def exclusive(name: str) -> Iterator[None]:
    """Hold the machine-wide test lock ``name`` (an ``fcntl.flock`` in the temporary folder) while inside."""
    path = Path(tempfile.gettempdir()) / f"aircraft-brake-gym-tests-{name}.lock"
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
