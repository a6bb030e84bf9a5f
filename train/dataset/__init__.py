"""The library of ``brake dataset``: offline-RL datasets (Minari) of a controller's landings.

:func:`fly_landings` flies ``landings`` landings of a policy the way ``brake train`` draws them:
``n_envs`` sub-envs (default 64, ``brake train``'s), sub-env i a brake campaign seeded with
``seed + i`` (a new brake and tire, then landing after landing on them as they wear, replaced at
the end of their lives), every landing's scenario drawn from the training distribution of the
split (``v1`` by default: randomized mass and runway friction, never one of the 32 test
scenarios). The landings are shared out in turns: landing j is the (j // n_envs)-th landing of
sub-env j % n_envs. Direct-mode policies run in the batched vector env
(:class:`brake_env.vector.AircraftBrakeVectorEnv`, its compiled step and lane kernels) with one
batched action call per control step (the PID as a compiled loop over the lanes, SB3 models and
batch callables as they are); other policies (the slip and residual action modes, the HUMS
observation, ``pid-adaptive``) in single envs stepped in lockstep. Sub-env i is bit for bit the
single env after ``reset(seed=seed + i)`` and ``reset()`` before each next landing (the vector
env's equivalence), so every episode can be flown again (:func:`replay_landing`).

:func:`write_dataset` stores them as a Minari dataset (Arrow storage) through Minari's storage API,
one Minari episode per landing: observations (T + 1 rows, the touchdown one first), actions as
applied (clipped to [-1, 1]), rewards, terminations, truncations; each episode's metadata holds the
landing summary (``info["landing"]``), the brake state after it (wear, tire, faults), the scenario,
the sub-env, its campaign seed and the landing's index in it. The dataset's metadata records the
kit version, the policy, seed, split, the env's id, keyword arguments and the policy's wrappers
(Minari's ``env_spec``: ``dataset.recover_environment()`` builds the env back). The dataset is
built in a temporary folder beside its target and moved into place at the end: an interrupted run
leaves no partial dataset, and ``overwrite`` replaces an existing one only once the new one is
complete. A run holds the dataset's write lock (``.NAME.lock`` beside it) from before the first
landing to the move, so that a second run writing the same name fails at once, and checks again at
the move that no dataset appeared meanwhile; a run killed outright (``SIGKILL``) leaves its work
folder (``.NAME.XXXX.tmp``), which the next run in that folder removes.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import ENV_IDS, __version__
from brake_env.files import LogBusyError, check_lock_free, jsonable, log_lock

from ..policies import Policy
from .landings import (
    DEFAULT_N_ENVS,
    TEST_SHARE,
    BatchPID,
    Landing,
    _env_kwargs,
    check_count,
    fly_landings,
    replay_landing,
    resolve_policy,
    resolve_split,
)

DATA_FORMAT = "arrow"
"""Minari storage format of the datasets (pyarrow; Minari's default, HDF5, needs h5py)."""


def check_dataset_id(dataset_id: str) -> str:
    """A Minari dataset id ``(namespace/)name-v<version>``, else ``ValueError``."""
    from minari.dataset.minari_dataset import parse_dataset_id

    try:
        if not isinstance(dataset_id, str):
            raise ValueError
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):
        raise ValueError(
            f"dataset name {dataset_id!r} is not a Minari dataset id: use (namespace/)name-v<version>, "
            "e.g. brake/pid-v0"
        ) from None
    return dataset_id


def datasets_root(root: str | os.PathLike | None = None) -> Path:
    """Where datasets live: ``root``, else ``MINARI_DATASETS_PATH``, else Minari's ``~/.minari/datasets``."""
    if root is not None:
        path = Path(root)
    else:
        env = os.environ.get("MINARI_DATASETS_PATH")
        path = Path(env) if env else Path.home() / ".minari" / "datasets"
    return path.expanduser().absolute()  # (Minari's storage joins relative paths twice)


# ---- the Minari dataset -----------------------------------------------------------------------
@contextlib.contextmanager
def _datasets_path(root: Path) -> Iterator[None]:
    """``MINARI_DATASETS_PATH`` set to ``root`` for the block (Minari's namespace helpers read it)."""
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def dataset_path(dataset_id: str, root: str | os.PathLike | None = None) -> Path:
    """The folder of dataset ``dataset_id`` under the datasets root (``minari.load_dataset`` reads
    ``<it>/data``)."""
    return datasets_root(root) / check_dataset_id(dataset_id)


def check_target(dataset_id: str, root: str | os.PathLike | None = None, overwrite: bool = False) -> Path:
    """The dataset's folder, checked before any landing is flown: ``ValueError`` if it exists and
    ``overwrite`` is not set, or if it is something else than a dataset (a file, a namespace)."""
    target = dataset_path(dataset_id, root)
    if target.exists() or target.is_symlink():
        if not overwrite:
            raise ValueError(
                f"dataset {dataset_id!r} already exists in {target.parent}: pass --overwrite to replace it"
            )
        if not (target.is_dir() and (target / "data").is_dir()):
            raise ValueError(f"{target} is not a Minari dataset (no data folder): not replacing it")
    return target


def write_dataset(
    dataset_id: str,
    policy: str | Policy | Any = "pid",
    landings: int = 1,
    seed: int = 0,
    n_envs: int = DEFAULT_N_ENVS,
    split: str | None = None,
    include_test: bool = False,
    env: str | None = None,
    root: str | os.PathLike | None = None,
    overwrite: bool = False,
    progress: bool = False,
    description: str | None = None,
) -> dict[str, Any]:
    """Fly the landings (:func:`fly_landings`) and store them as Minari dataset ``dataset_id``
    under ``root`` (default: ``MINARI_DATASETS_PATH``, else ``~/.minari/datasets``); returns a
    summary (path, episodes, steps, size in MB, mean return). ``ValueError`` for bad input, an
    existing dataset without ``overwrite``, or a path that is not a dataset, before anything is flown."""
    target = check_target(dataset_id, root, overwrite)
    landings = check_count("landings", landings)
    n_envs = check_count("n_envs", n_envs)
    pol = resolve_policy(policy, env)
    split_name = resolve_split(split, int(pol.env[1:]), include_test)
    spec_str = policy if isinstance(policy, str) else pol.name
    probe = pol.make_env(**_env_kwargs(pol, split_name))  # (the env the policy flies in, its wrappers included)
    obs_space, act_space, env_spec = probe.observation_space, probe.action_space, probe.spec
    probe.close()
    base = datasets_root(root)
    base.mkdir(parents=True, exist_ok=True)
    target.parent.mkdir(parents=True, exist_ok=True)
    with _writing(dataset_id, target):
        return _write_locked(
            dataset_id, target, base, policy, pol, spec_str, split_name, landings, seed, n_envs, split,
            include_test, env, overwrite, progress, description, obs_space, act_space, env_spec,
        )  # fmt: skip


_STALE = re.compile(r"^\.(?P<name>.+)\.[A-Za-z0-9_]+\.(tmp|old)$")
"""A dataset's hidden work folders: ``.NAME.XXXX.tmp`` (being built) and ``.NAME.XXXX.old`` (the
dataset it replaces, during the swap)."""


@contextlib.contextmanager
def _writing(dataset_id: str, target: Path) -> Iterator[None]:
    """Hold the write lock of dataset ``target`` (``.NAME.lock`` beside it, :func:`log_lock`) for
    the block: a second run writing the same dataset fails at once with one line. Under the lock,
    the work folders that killed runs left beside it (``.NAME.*.tmp``, ``.NAME.*.old``, for any
    dataset whose lock nobody holds) are removed; an ``.old`` one is the previous dataset, put back
    if the dataset itself is missing."""
    try:
        with log_lock(target.parent / f".{target.name}"):
            _clean_stale(target.parent)
            yield
    except LogBusyError as exc:
        pid = str(exc).rpartition("(pid ")[2].rstrip(")")
        raise ValueError(
            f"dataset {dataset_id!r} is being written by another run (pid {pid}): wait for it, or give another --out"
        ) from None


def _clean_stale(folder: Path) -> None:
    """Remove the work folders of killed ``write_dataset`` runs in ``folder`` (see :func:`_writing`)."""
    for p in sorted(folder.iterdir()):
        m = _STALE.match(p.name)
        if m is None or not p.is_dir() or p.is_symlink():
            continue
        if not ((p / "data").is_dir() or not any(p.iterdir())):  # (only what a dataset run makes: data/, or empty)
            continue
        name = m.group("name")
        try:
            check_lock_free(folder / f".{name}")
        except LogBusyError:  # (a live run's)
            continue
        if p.name.endswith(".old") and not ((folder / name).exists() or (folder / name).is_symlink()):
            with contextlib.suppress(OSError):  # (killed inside the swap: the old dataset goes back)
                os.rename(p, folder / name)
            continue  # (never removed unless the swap finished)
        shutil.rmtree(p, ignore_errors=True)


def _write_locked(
    dataset_id, target, base, policy, pol, spec_str, split_name, landings, seed, n_envs, split, include_test, env,
    overwrite, progress, description, obs_space, act_space, env_spec,
) -> dict[str, Any]:  # fmt: skip
    """:func:`write_dataset`'s work, under the dataset's write lock."""
    if not overwrite and (target.exists() or target.is_symlink()):  # (a run that finished while this one started)
        raise ValueError(f"dataset {dataset_id!r} already exists in {target.parent}: pass --overwrite to replace it")
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.dataset.minari_storage import MinariStorage
    from minari.namespace import create_namespace, list_local_namespaces

    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    try:
        data = tmp / "data"
        storage = MinariStorage.new(
            data, observation_space=obs_space, action_space=act_space, env_spec=env_spec,
            data_format=DATA_FORMAT,
        )  # fmt: skip
        writer = _ArrowWriter(data, obs_space, act_space)
        steps, returns, metas, ids = 0, [], [], []
        for land in fly_landings(policy, landings, seed, n_envs, split, include_test, env, progress):
            writer.write(land)
            steps += land.steps
            returns.append(float(land.summary["return"]))
            metas.append(land.metadata())
            ids.append(land.index)
        writer.finish(landings, steps)
        storage.update_episode_metadata(metas, ids)
        from minari.utils import __version__ as minari_version

        version = int(pol.env[1:])
        storage.update_metadata(
            {
                "dataset_id": dataset_id,
                "algorithm_name": spec_str,
                "description": description
                or (
                    f"{landings} landings of the {spec_str} controller on {ENV_IDS[pol.env]}, brake and tire "
                    f"wear persisting over {min(n_envs, landings)} brake campaigns (seeds {seed}..."
                    f"{seed + min(n_envs, landings) - 1}), scenarios drawn from the {split_name!r} split"
                    + (" and the 32 test scenarios" if include_test else " (test scenarios kept out)")
                ),
                "minari_version": minari_version,
                "requirements": [f"aircraft-brake-gym>={__version__}"],
                "brake": jsonable(
                    {
                        "kit_version": __version__,
                        "policy": spec_str,
                        "action_mode": pol.action_mode,
                        "env": pol.env,
                        "env_id": ENV_IDS[pol.env],
                        "env_version": version,
                        "env_kwargs": _env_kwargs(pol, split_name),
                        "health_obs": bool(pol.env_kwargs.get("health_obs")),
                        "seed": int(seed),
                        "landings": landings,
                        "n_envs": min(n_envs, landings),
                        "split": split_name,
                        "include_test": bool(include_test),
                        "test_share": TEST_SHARE if include_test else 0.0,
                    }
                ),
                "dataset_size": storage.get_size(),
            }
        )
        ns = parse_dataset_id(dataset_id)[0]
        if ns is not None:
            with _datasets_path(base):
                if ns not in list_local_namespaces():
                    create_namespace(ns)
        old = None
        if target.exists() or target.is_symlink():  # (checked again at the move, under the lock)
            if not overwrite:
                raise ValueError(
                    f"dataset {dataset_id!r} appeared in {target.parent} while this run flew (written by another "
                    "program): not replacing it without --overwrite; this run's landings were discarded"
                )
            old = target.with_name(f".{target.name}.{os.getpid()}.old")
            os.replace(target, old)
        try:
            os.rename(tmp, target)  # (a folder never replaces a non-empty folder)
        except BaseException:
            if old is not None:  # (the dataset that was there goes back: nothing the user had is lost)
                os.replace(old, target)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    mean = float(np.mean(returns))
    return {
        "dataset_id": dataset_id,
        "path": str(target),
        "episodes": landings,
        "steps": steps,
        "size_MB": _size_mb(target),
        "mean_return": mean if math.isfinite(mean) else None,
    }


def _size_mb(folder: Path) -> float:
    return round(sum(p.stat().st_size for p in folder.rglob("*") if p.is_file()) / 1e6, 1)


class _ArrowWriter:
    """Minari's Arrow storage (its ``update_episodes``) fed ``BATCH`` episodes at a time, without
    re-measuring and re-writing the dataset's size after each episode (once, at the end)."""

    BATCH = 32

    def __init__(self, data: Path, obs_space, act_space):
        from minari.dataset._storages.arrow_storage import ArrowStorage

        class _Storage(ArrowStorage):
            def get_size(self) -> float:  # (the size is measured once, by write_dataset)
                return 0.0

            def update_metadata(self, metadata: dict) -> None:
                if set(metadata) != {"dataset_size"}:  # (each episode's size update: skipped)
                    super().update_metadata(metadata)

        self.storage = _Storage(data, obs_space, act_space, jpeg_encoding=True)
        self._pending: list = []

    def write(self, land: Landing) -> None:
        from minari.data_collector.episode_buffer import EpisodeBuffer

        self._pending.append(
            EpisodeBuffer(
                id=land.index,
                seed=land.campaign_seed if land.campaign_landing == 0 else None,
                observations=land.observations,
                actions=land.actions,
                rewards=land.rewards,
                terminations=land.terminations,
                truncations=land.truncations,
            )
        )
        if len(self._pending) >= self.BATCH:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            self.storage.update_episodes(self._pending)
            self._pending = []

    def finish(self, episodes: int, steps: int) -> None:
        self._flush()
        self.storage.update_metadata({"total_episodes": int(episodes), "total_steps": int(steps)})


__all__ = [
    "DATA_FORMAT",
    "DEFAULT_N_ENVS",
    "BatchPID",
    "Landing",
    "check_dataset_id",
    "check_target",
    "dataset_path",
    "datasets_root",
    "fly_landings",
    "replay_landing",
    "write_dataset",
]
