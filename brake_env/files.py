"""Files written so that nothing a user saved is ever lost or half-written.

Every file the kit writes (brake states, the nominal wear model, calibration,
CLI JSON/CSV/markdown/PNG outputs, trained models and their metadata) goes
through :func:`atomic_open`: the data is written to a temporary file in the
target's folder, flushed and ``fsync``-ed, then moved over the target with
``os.replace`` (atomic on POSIX and Windows). A reader sees the old file or the
new one, never a mix; a write that fails midway (disk full, an exception in the
writer, Ctrl-C) leaves the previous file intact and removes the temporary file.

Long runs that produce records one at a time append them to a
:class:`JsonLinesLog` (one JSON object per line, each line flushed and fsync-ed
as it is written), which a later run reads back to resume; a torn last line
(the process killed inside a write) is dropped on reading.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open ``path`` for writing, atomically: the file appears only if the block ends normally.

    ``mode`` is ``"w"`` (text, UTF-8 unless ``encoding`` is given) or ``"wb"``; extra keyword
    arguments go to :func:`open` (e.g. ``newline=""`` for CSV). Missing parent folders are
    created. On any exception the target is left as it was and the exception propagates;
    an ``OSError`` is re-raised with the target's name in its message.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes whole files: mode must be 'w' or 'wb', got {mode!r}")
    target = Path(path)
    if target.is_dir():
        raise IsADirectoryError(f"cannot write {target}: it is a folder")
    folder = target.parent
    folder.mkdir(parents=True, exist_ok=True)
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    try:
        with open(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        # keep the permissions an existing file had (mkstemp creates 0600)
        try:
            os.chmod(tmp, os.stat(target).st_mode & 0o7777 if target.exists() else 0o666 & ~_umask())
        except OSError:
            pass
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and str(target) not in str(exc):
            raise OSError(exc.errno, f"could not write {target} (previous file left intact): {exc}") from exc
        raise
    _fsync_dir(folder)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, "w") as f:
        f.write(text)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_open`)."""
    with atomic_open(path, "wb") as f:
        f.write(data)


def jsonable(x: Any) -> Any:
    """``x`` with NumPy scalars/arrays as Python numbers/lists and non-finite floats as ``None``."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None
    return x


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = 2) -> None:
    """``obj`` as JSON (via :func:`jsonable`: NaN and inf become ``null``), written atomically."""
    atomic_write_text(path, json.dumps(jsonable(obj), indent=indent) + "\n")


def read_json_file(path: str | Path, what: str, object_pairs_hook: Any = None) -> Any:
    """The JSON document in ``path``; every way it can fail raises ``ValueError`` naming the file
    (``object_pairs_hook``: as :func:`json.loads`'; a ``ValueError`` it raises names the file too)."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} file {p} is a folder")
    try:
        text = p.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ValueError(f"{what} file {p} does not exist") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"corrupt {what} file {p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except OSError as exc:
        raise ValueError(f"cannot read {what} file {p}: {exc.strerror or exc}") from None
    try:
        return json.loads(text, object_pairs_hook=object_pairs_hook)
    except json.JSONDecodeError as exc:
        raise ValueError(f"corrupt {what} file {p}: {exc}") from None
    except ValueError as exc:  # (from the hook)
        raise ValueError(f"{what} file {p}: {exc}") from None
    except RecursionError:
        raise ValueError(f"corrupt {what} file {p}: JSON nested too deeply") from None


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """Raise ``ValueError`` unless a file can be written at ``path`` (checked before long work).

    The path must not be a folder, and its nearest existing parent must be a writable folder.
    Nothing is created.
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} {p} is a folder; give a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{what} {p} is not writable")
    parent = p.parent
    while not parent.exists():
        if parent.parent == parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{what} {p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {p}: folder {parent} is not writable")
    return p


def check_writable_dir(path: str | os.PathLike, what: str = "output folder") -> Path:
    """Raise ``ValueError`` unless ``path`` is (or can be created as) a writable folder."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what} {p} exists and is not a folder")
    probe = p if p.exists() else p.parent
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {p}: {probe} is not a writable folder")
    return p


class JsonLinesLog:
    """An append-only JSON Lines file: one record per line, durable as soon as it is written.

    The first line is a header (``{"header": ...}``) describing the run, so that a resumed
    run can check that it continues the same experiment.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def read(self) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
        """(header, records) of an existing log; a torn last line is dropped (and cut off the file).

        Raises ``ValueError`` if a line other than the last is not JSON (the file is not such a log).
        """
        if not self.path.exists():
            return None, []
        raw = self.path.read_bytes()
        lines = raw.split(b"\n")
        good_end = 0
        header, records = None, []
        for k, line in enumerate(lines):
            if not line.strip():
                good_end += len(line) + 1
                continue
            last = k == len(lines) - 1  # no newline after it: maybe torn
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                if last:
                    break
                raise ValueError(f"{self.path} line {k + 1} is not JSON: not a JSON Lines log of this kit") from None
            if last:
                break  # complete JSON but no newline: the write may not have finished; redo it
            if not isinstance(obj, dict):
                raise ValueError(f"{self.path} line {k + 1} is not a JSON object")
            if k == 0 and "header" in obj:
                header = obj["header"]
            else:
                records.append(obj)
            good_end += len(line) + 1
        if good_end < len(raw):
            with open(self.path, "r+b") as f:
                f.truncate(good_end)
                f.flush()
                os.fsync(f.fileno())
        return header, records

    def start(self, header: dict[str, Any]) -> None:
        """Start a new log with ``header`` (atomically replacing any file there)."""
        atomic_write_text(self.path, json.dumps({"header": jsonable(header)}) + "\n")

    def append(self, record: dict[str, Any]) -> None:
        """Append one record (one ``write`` of a whole line, then flush and fsync)."""
        line = (json.dumps(jsonable(record)) + "\n").encode()
        with open(self.path, "ab") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
