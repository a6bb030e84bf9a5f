"""Where independent tasks run: local processes (``local``) or a Ray cluster (``ray``).

The kit's long runs are made of independent pieces: the brake lives of a Monte Carlo, the seeds
of a benchmark. :func:`imap_unordered` runs ``fn(item)`` for every item and yields the results as
they finish, on either backend, so that the caller writes each one to its resumable log at once:

* ``local``: a fork :class:`multiprocessing.Pool` of ``processes`` workers on this machine;
* ``ray``: :func:`ray.remote` tasks, each over a chunk of ``chunk`` items, on the cluster that
  :func:`ray_init` connects to (``address``: ``None`` starts a local Ray instance; ``"auto"`` joins
  the cluster this machine belongs to, ``ray://HOST:10001`` a remote one through Ray Client).
  Results stream back chunk by chunk (:func:`ray.wait`); Ctrl-C cancels the tasks still running.

Every task computes the same function of the same arguments on either backend, so the results
are identical (a test checks it). The Ray backend needs the optional extra
``pip install "aircraft-brake-gym[ray]"``; on a real cluster every node needs the kit installed
(the same version), e.g. through a ``runtime_env`` or the cluster's image.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable, Iterable, Iterator
from multiprocessing import get_context
from typing import Any

from brake_env.threads import configure_threads

BACKENDS = ("local", "ray")


def check_backend(backend: str) -> str:
    """``backend`` itself, or ``ValueError`` naming the choices."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    return backend


def _ignore_sigint() -> None:  # workers: Ctrl-C is the parent's to handle (one message, no tracebacks)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def import_ray():
    """The ``ray`` module, or ``ImportError`` saying how to install it."""
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            'the Ray backend needs Ray: pip install "aircraft-brake-gym[ray]" (Ray 2.x with Tune)'
        ) from exc
    return ray


def ray_init(address: str | None = None, num_cpus: int | None = None) -> Any:
    """Connect to Ray once per process (a second call with Ray running keeps that connection).

    ``address``: ``None`` starts a local instance with ``num_cpus`` CPUs (default: all of this
    machine's); ``"auto"`` or ``"HOST:6379"`` joins a running cluster from one of its nodes;
    ``"ray://HOST:10001"`` connects from outside through Ray Client. The kit's packages travel
    to the workers as the working directory's modules only if the cluster has them installed.
    """
    ray = import_ray()
    if not ray.is_initialized():
        kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
        if address is None:
            kw["num_cpus"] = num_cpus or os.cpu_count() or 1
            # Ray starts its workers at nice 15: on a machine busy with anything else they starve
            # (a brake life took 26 s of wall time for 1 s of CPU); the local backend's workers run at 0
            os.environ.setdefault("RAY_worker_niceness", "0")
        else:
            kw["address"] = address
        ray.init(**kw)
    return ray


def cluster_cpus() -> int:
    """CPUs of the connected Ray cluster (at least 1)."""
    ray = import_ray()
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def _run_chunk(fn: Callable[[Any], Any], items: list) -> list:
    # a Ray worker on another node does not inherit the driver's environment: the kit's thread
    # settings, before the worker's first kernel (local workers inherit them from the program)
    configure_threads()
    return [fn(x) for x in items]


def default_chunk(n_items: int, workers: int) -> int:
    """Items per Ray task: about four tasks per worker (load balance) and at most 16 items each
    (a result streams back, and is saved, at least every 16 items)."""
    return max(1, min(16, -(-n_items // (4 * max(1, workers)))))


def imap_unordered(
    fn: Callable[[Any], Any],
    items: Iterable,
    backend: str = "local",
    *,
    processes: int | None = None,
    address: str | None = None,
    chunk: int | None = None,
) -> Iterator[Any]:
    """``fn(item)`` for every item, yielded as each finishes (any order).

    ``fn`` must be a picklable module-level function. ``processes``: local workers (default: this
    machine's CPUs; with Ray and no ``address``, the CPUs of the local Ray instance). ``chunk``:
    items per Ray task (default :func:`default_chunk`); at most :data:`IN_FLIGHT_PER_CPU` tasks
    per cluster CPU are submitted at a time. Stopping the iteration early (Ctrl-C, an exception in
    the caller, ``close()``) terminates the local workers, or submits no more Ray tasks (those in
    flight finish, their results dropped).
    """
    check_backend(backend)
    todo = list(items)
    if not todo:
        return
    if backend == "local":
        yield from _local(fn, todo, processes)
    else:
        yield from _ray(fn, todo, processes, address, chunk)


def pool_context() -> str:
    """The start method of the kit's local process pools: ``"fork"`` (the workers inherit the
    imported modules and compiled kernels), or ``"forkserver"`` once Ray runs in this process:
    forking after ``ray.init`` copies gRPC's threads' locks into the child, which can abort the
    parent (ray-project/ray#22909)."""
    ray = sys.modules.get("ray")
    return "forkserver" if ray is not None and getattr(ray, "is_initialized", lambda: False)() else "fork"


def _local(fn, todo: list, processes: int | None) -> Iterator[Any]:
    processes = processes or os.cpu_count() or 1
    pool = get_context(pool_context()).Pool(processes, initializer=_ignore_sigint)
    try:
        yield from pool.imap_unordered(fn, todo, chunksize=1)
        pool.close()
    finally:
        pool.terminate()
        pool.join()


def _ray(fn, todo: list, processes: int | None, address: str | None, chunk: int | None) -> Iterator[Any]:
    ray = ray_init(address, processes)
    remote = ray.remote(num_cpus=1)(_run_chunk)
    fn_ref = ray.put(fn)
    cpus = cluster_cpus()
    size = chunk or default_chunk(len(todo), cpus)
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    window = IN_FLIGHT_PER_CPU * cpus
    pending: list = []
    submitted = 0
    while submitted < len(chunks) or pending:
        while submitted < len(chunks) and len(pending) < window:
            pending.append(remote.remote(fn_ref, chunks[submitted]))
            submitted += 1
        ready, pending = ray.wait(pending, num_returns=1)
        yield from ray.get(ready[0])


IN_FLIGHT_PER_CPU = 2
"""Ray tasks in flight per cluster CPU (one running, one queued behind it): the rest are submitted
as results come back. Stopping the iteration early therefore submits nothing more and leaves at
most this many tasks per CPU to finish, their results dropped; nothing is cancelled, because
Ray 2.x can abort the *driver* when a task cancellation races the task's completion ("Check
failed: it != submissible_tasks_.end()", ray-project/ray#54846; the suite's early-stop test hit it
about once in four runs, with ``force=True`` and with ``force=False``)."""
