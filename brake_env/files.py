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
(the process killed inside a write) is dropped on reading. Every line is checked as it is
read (a second header, a non-finite number, and, where the reader gives one, a record that does
not fit its :class:`Field` schema or repeats an earlier record's key are errors naming
``LOG:LINE``), and a run that writes a log holds its :func:`log_lock` (``LOG.lock``), so that a
second writer gets a one-line error instead of mixing two runs in one file.

What the tools wrote is noted (:func:`written`), so that Ctrl-C can say what was kept.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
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
    if target.is_symlink():  # (the file a link names is written, the link kept)
        target = Path(os.path.realpath(target))
    if target.is_dir():
        raise IsADirectoryError(f"cannot write {target}: it is a folder")
    if target.exists() and not target.is_file():  # (/dev/null, /dev/full, a FIFO: never replaced by a file)
        raise OSError(errno.EINVAL, f"cannot write {target}: not a regular file (a device, a pipe or a socket)")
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
        _note_written(target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and str(target) not in str(exc):
            raise OSError(exc.errno, f"could not write {target} (previous file left intact): {exc}") from exc
        raise
    _fsync_dir(folder)


_WRITTEN: dict[str, None] = {}


def _note_written(path: str | os.PathLike) -> None:
    _WRITTEN[str(path)] = None


def written() -> list[str]:
    """The files written (atomically, or appended to a :class:`JsonLinesLog`) by this process since
    the last :func:`forget_written`, in the order first written: what a CLI says it kept on Ctrl-C."""
    return list(_WRITTEN)


def forget_written() -> None:
    """Start a new :func:`written` list (a CLI does it when it starts)."""
    _WRITTEN.clear()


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


def _probe_folder(folder: Path, name: str, what: str, p: Path) -> None:
    """Create and remove a temporary file in ``folder`` (as :func:`atomic_open` will): a folder
    that exists but cannot hold files (``/proc``, a read-only mount, no inode left) fails now with
    ``ValueError``, not after the work. Permission bits alone do not tell (root passes them)."""
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise ValueError(f"{what} {p}: cannot create a file in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def check_writable(path: str | os.PathLike, what: str = "output") -> Path:
    """Raise ``ValueError`` unless a file can be written at ``path`` (checked before long work).

    The path must not be a folder, and its nearest existing parent must be a folder in which a
    file can be created: a temporary sibling is created there and removed (the file itself and
    missing folders are not created).
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what} {p} is a folder; give a file name")
    if p.exists() and not p.is_file():
        raise ValueError(f"{what} {p} is not a regular file (a device, a pipe or a socket): give a file name")
    if p.exists() and not os.access(p, os.W_OK):
        raise ValueError(f"{what} {p} is not writable")
    parent = Path(os.path.realpath(p)).parent if p.is_symlink() else p.parent
    while not parent.exists():
        if parent.parent == parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise ValueError(f"{what} {p}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {p}: folder {parent} is not writable")
    _probe_folder(parent, p.name or "output", what, p)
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
    _probe_folder(probe, p.name or "output", what, p)
    return p


@dataclass(frozen=True)
class Field:
    """One field of a log record's schema (:func:`check_record`).

    ``kind``: ``"int"`` (not a bool), ``"number"`` (int or float, finite), ``"str"``, ``"bool"``,
    ``"list"``, ``"dict"`` or ``"any"``; ``required``: the record must have it; ``nullable``: it may
    be ``null``; ``low``/``high``: inclusive bounds of a number; ``choices``: the values allowed;
    ``items``: for a list, the schema of each of its items (dicts).
    """

    kind: str
    required: bool = True
    nullable: bool = False
    low: float | None = None
    high: float | None = None
    choices: tuple | None = None
    items: Mapping[str, Field] | None = None


_KINDS = {"int": "an integer", "number": "a number", "str": "a string", "bool": "true or false",
          "list": "a list", "dict": "an object", "any": "a value"}  # fmt: skip


def _field_problem(name: str, v: Any, f: Field) -> str | None:
    if v is None:
        return None if f.nullable else f"{name!r} must be {wanted(f)}, got null"
    ok = {
        "int": isinstance(v, int) and not isinstance(v, bool),
        "number": isinstance(v, (int, float)) and not isinstance(v, bool),
        "str": isinstance(v, str),
        "bool": isinstance(v, bool),
        "list": isinstance(v, list),
        "dict": isinstance(v, dict),
        "any": True,
    }[f.kind]
    if not ok or (f.low is not None and v < f.low) or (f.high is not None and v > f.high):
        return f"{name!r} must be {wanted(f)}, got {json.dumps(v)[:60]}"
    if f.choices is not None and v not in f.choices:
        return f"{name!r} must be one of {list(f.choices)}, got {json.dumps(v)[:60]}"
    if f.items is not None:
        for j, item in enumerate(v):
            if not isinstance(item, dict):
                return f"{name}[{j}] must be an object, got {json.dumps(item)[:60]}"
            why = check_record(item, f.items)
            if why is not None:
                return f"{name}[{j}]: {why}"
    return None


def wanted(f: Field) -> str:
    """What a value of field ``f`` must be, as an error message says it (``a number in [0, 1]``)."""
    return f"{_KINDS[f.kind]}{_bounds(f)}"


def _bounds(f: Field) -> str:
    if f.low is not None and f.high is not None:
        return f" in [{f.low:g}, {f.high:g}]"
    if f.low is not None:
        return f" >= {f.low:g}"
    return f" <= {f.high:g}" if f.high is not None else ""


def non_finite(x: Any, where: str = "") -> str | None:
    """The path of the first NaN or infinity in ``x`` (JSON's ``NaN``/``Infinity``), else None."""
    if isinstance(x, float) and not math.isfinite(x):
        return where or "the record"
    if isinstance(x, dict):
        for k, v in x.items():
            bad = non_finite(v, f"{where}.{k}" if where else str(k))
            if bad is not None:
                return bad
    elif isinstance(x, list):
        for j, v in enumerate(x):
            bad = non_finite(v, f"{where}[{j}]")
            if bad is not None:
                return bad
    return None


def check_record(record: Mapping[str, Any], schema: Mapping[str, Field]) -> str | None:
    """Why ``record`` does not fit ``schema`` (a missing field, a wrong type, a value out of its
    range), or None if it fits. Fields the schema does not name are allowed."""
    for name, f in schema.items():
        if name not in record:
            if f.required:
                return f"missing {name!r}"
            continue
        why = _field_problem(name, record[name], f)
        if why is not None:
            return why
    return None


class LogBusyError(ValueError):
    """Another process holds the log's :func:`log_lock`."""


@contextlib.contextmanager
def log_lock(path: str | os.PathLike) -> Iterator[Path]:
    """Hold the write lock of the log (or run folder) ``path`` for the block: an advisory lock
    (``fcntl.flock``, non-blocking) on ``path.lock``, which holds the writer's pid. A second
    writer raises :class:`LogBusyError` (``PATH is being written by another process (pid N)``)
    at once. The lock file is removed on release; the OS releases the lock of a killed process.
    (Where ``fcntl`` does not exist, nothing is locked.)"""
    target = Path(path)
    lock = target.with_name(target.name + ".lock")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield lock
        return
    lock.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            try:
                pid = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
            finally:
                os.close(fd)
            raise LogBusyError(f"{target} is being written by another process (pid {pid})") from None
        try:  # the file may have been removed by the holder releasing it: lock the one at the path
            same = os.stat(lock).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield lock
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock)
        os.close(fd)  # (releases the lock)


def check_lock_free(path: str | os.PathLike) -> None:
    """Raise :class:`LogBusyError` if another process holds the :func:`log_lock` of ``path`` now
    (a check before a tool's other checks, so that a second writer hears why; creates nothing)."""
    lock = Path(path).with_name(Path(path).name + ".lock")
    try:
        import fcntl

        fd = os.open(lock, os.O_RDWR)
    except (ImportError, OSError):  # no lock file: nobody holds it
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        pid = os.read(fd, 32).decode(errors="replace").strip() or "unknown"
        raise LogBusyError(f"{path} is being written by another process (pid {pid})") from None
    finally:
        os.close(fd)  # (and the probe's lock with it)


class JsonLinesLog:
    """An append-only JSON Lines file: one record per line, durable as soon as it is written.

    The first line is a header (``{"header": ...}``) describing the run, so that a resumed
    run can check that it continues the same experiment.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)

    def lock(self):
        """:func:`log_lock` of this log (hold it while the run writes the log)."""
        return log_lock(self.path)

    def read(
        self,
        schema: Mapping[str, Field] | None = None,
        key: Callable[[dict[str, Any]], Any] | None = None,
        check: Callable[[dict[str, Any], dict[str, Any] | None], str | None] | None = None,
    ) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
        """(header, records) of an existing log; a torn last line is dropped (and cut off the file).

        Raises ``ValueError`` naming ``LOG:LINE`` if a line other than the last is not JSON (the file
        is not such a log), is not an object, holds a second header or a NaN/infinity, or, where
        given, does not fit ``schema`` (:func:`check_record`), fails ``check(record, header)`` (which
        returns the reason) or has the ``key`` of an earlier record.
        """
        if not self.path.exists():
            return None, []
        raw = self.path.read_bytes()
        lines = raw.split(b"\n")
        good_end = 0
        header, records = None, []
        seen: dict[Any, int] = {}
        for k, line in enumerate(lines):
            if not line.strip():
                good_end += len(line) + 1
                continue
            last = k == len(lines) - 1  # no newline after it: maybe torn
            where = f"{self.path}:{k + 1}"
            try:
                obj = json.loads(line)
            except (json.JSONDecodeError, UnicodeDecodeError):
                if last:
                    break
                raise ValueError(f"{where}: not JSON: not a JSON Lines log of this kit") from None
            if last:
                break  # complete JSON but no newline: the write may not have finished; redo it
            if not isinstance(obj, dict):
                raise ValueError(f"{where}: not a JSON object")
            bad = non_finite(obj)
            if bad is not None:
                raise ValueError(f"{where}: {bad} is not a finite number (NaN or infinity)")
            if "header" in obj:
                if header is not None or records:
                    raise ValueError(f"{where}: a second header (two runs in one log)")
                if not isinstance(obj["header"], dict):
                    raise ValueError(f"{where}: the header must be a JSON object")
                header = obj["header"]
            else:
                why = check_record(obj, schema) if schema is not None else None
                if why is None and check is not None:
                    why = check(obj, header)
                if why is not None:
                    raise ValueError(f"{where}: {why}")
                if key is not None:
                    kv = key(obj)
                    if kv in seen:
                        raise ValueError(f"{where}: {kv} again (first on line {seen[kv]})")
                    seen[kv] = k + 1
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

    def rewrite(self, header: dict[str, Any], records: list[dict[str, Any]]) -> None:
        """Replace the log with ``header`` and ``records`` (atomically: the old file or the new one)."""
        lines = [json.dumps({"header": jsonable(header)}), *(json.dumps(jsonable(r)) for r in records)]
        atomic_write_text(self.path, "\n".join(lines) + "\n")

    def append(self, record: dict[str, Any]) -> None:
        """Append one record (one ``write`` of a whole line, then flush and fsync)."""
        line = (json.dumps(jsonable(record)) + "\n").encode()
        with open(self.path, "ab") as f:
            f.write(line)
            f.flush()
            os.fsync(f.fileno())
        _note_written(self.path)
