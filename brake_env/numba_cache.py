"""Guard against stale numba caches across modules.

numba's on-disk cache (``cache=True``) is invalidated by edits of the cached
function's *own* source file only. A kernel that calls (and inlines) kernels of
another module would silently keep the old machine code after that other
module changed. :func:`drop_stale_cache` deletes a module's cache files when
any source it depends on is newer than them. (Default cache location only; with
``NUMBA_CACHE_DIR`` set it does nothing.)
"""

from __future__ import annotations

import os


def drop_stale_cache(module_file: str, dependencies: tuple[str, ...]) -> None:
    """Delete ``module_file``'s numba cache files older than any of ``dependencies`` (paths)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    try:
        here = os.path.dirname(os.path.abspath(module_file))
        stem = os.path.splitext(os.path.basename(module_file))[0] + "."
        cache = os.path.join(here, "__pycache__")
        newest = max(os.path.getmtime(d) for d in dependencies)
        for name in os.listdir(cache):
            if name.startswith(stem) and name.endswith((".nbi", ".nbc")):
                path = os.path.join(cache, name)
                if os.path.getmtime(path) < newest:
                    os.remove(path)
    except OSError:
        pass


def kernel_sources(*names: str) -> tuple[str, ...]:
    """Paths of ``brake_env`` modules by name (``"kernels"`` -> .../brake_env/kernels.py)."""
    here = os.path.dirname(os.path.abspath(__file__))
    return tuple(os.path.join(here, f"{n}.py") for n in names)
