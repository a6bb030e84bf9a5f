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
import dataclasses
import math
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import ENV_IDS, __version__
from brake_env import kernels as K
from brake_env.files import LogBusyError, check_lock_free, jsonable, log_lock
from brake_env.params import SCENARIOS
from brake_env.splits import SPLITS, get_split

from .policies import Policy, as_policy, load_policy

DATA_FORMAT = "arrow"
"""Minari storage format of the datasets (pyarrow; Minari's default, HDF5, needs h5py)."""

DEFAULT_N_ENVS = 64
"""Sub-envs (brake campaigns) by default: ``brake train``'s ``--n-envs``."""

TEST_SHARE = 0.5
"""With ``include_test``: the probability that a landing is on one of the 32 test scenarios."""

_TEST_KEY = 0xDA7A5E7
"""Second word of the generator that picks the test-scenario landings (``include_test``)."""


@dataclasses.dataclass
class Landing:
    """One recorded landing: a Minari episode and its metadata."""

    index: int
    """Episode id: landing ``index`` is the ``index // n_envs``-th of sub-env ``index % n_envs``."""
    sub_env: int
    campaign_seed: int
    campaign_landing: int
    """0-based index of the landing in its sub-env's campaign (0: the seeded reset)."""
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    summary: dict[str, Any]
    brake_state: dict[str, Any]
    test_scenario: bool
    """The landing was on one of the 32 test scenarios."""
    held_out: bool
    """The landing's scenario is one the split holds out."""
    scenario_option: str | None = None
    """The scenario its reset was given (``include_test``'s test-scenario landings), else None (drawn)."""

    @property
    def steps(self) -> int:
        return int(self.rewards.shape[0])

    def metadata(self) -> dict[str, Any]:
        """The episode metadata stored with it (JSON values)."""
        return jsonable(
            {
                "scenario": self.summary["scenario"],
                "family": self.summary["family"],
                "test_scenario": self.test_scenario,
                "held_out": self.held_out,
                "scenario_option": self.scenario_option,
                "sub_env": self.sub_env,
                "campaign_seed": self.campaign_seed,
                "campaign_landing": self.campaign_landing,
                "return": float(self.summary["return"]),  # (the env's running sum of the rewards)
                "landing": self.summary,
                "brake_state": self.brake_state,
            }
        )


# ---- checks -------------------------------------------------------------------------------
def check_count(name: str, value: Any) -> int:
    """``value`` as an int >= 1, else ``ValueError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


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


def resolve_split(split: str | None, version: int, include_test: bool) -> str:
    """The split name the landings are drawn from (default: ``v1`` in v1, ``paper32`` in v0);
    ``ValueError`` for an unknown one, or for one that trains on the test scenarios themselves
    (``paper32``) without ``include_test``."""
    name = split if split is not None else ("v1" if version >= 1 else "paper32")
    if name not in SPLITS:
        raise ValueError(f"unknown split {name!r}; expected one of {sorted(SPLITS)}")
    if not get_split(name).randomized and not include_test:
        raise ValueError(
            f"split {name!r} trains on the 32 test scenarios themselves: pass --include-test to put them "
            "in the dataset, or draw from a randomized split (--split v1)"
        )
    return name


def resolve_policy(policy: str | Policy | Any, env: str | None = None) -> Policy:
    """The :class:`train.policies.Policy` of a spec (:func:`train.policies.load_policy`), a Policy or a callable."""
    if isinstance(policy, str):
        return load_policy(policy, env=env)
    return as_policy(policy, env=env)


# ---- the batched PID ----------------------------------------------------------------------
_PID_LANES = None


def _pid_lanes():
    """The compiled PID loop over lanes (compiled at first use, cached on disk)."""
    global _PID_LANES
    if _PID_LANES is None:
        import numba as nb

        import baselines.pid as pid_module
        from brake_env.numba_cache import drop_stale_cache, kernel_sources

        drop_stale_cache(__file__, (*kernel_sources("kernels"), pid_module.__file__))
        pid_update = pid_module.pid_update
        n_obs = K.N_OBS

        @nb.njit(cache=True, error_model="numpy")
        def pid_lanes(C, g, obs, start, out):  # pragma: no cover - compiled
            d = obs.shape[1]
            for i in range(obs.shape[0]):
                if start[i]:
                    C[i, :] = 0.0
                out[i] = np.float32(pid_update(C[i], g, obs[i, d - n_obs :], g[0]))

        _PID_LANES = pid_lanes
    return _PID_LANES


class BatchPID:
    """The reference PID on K lanes at once: one compiled call per control step, each lane's action
    bit for bit :class:`baselines.PIDPolicy`'s (the same :func:`baselines.pid.pid_update`)."""

    def __init__(self, lanes: int, params=None):
        from baselines.pid import N_CSTATE, PIDParams

        self._fn = _pid_lanes()
        self._g = (params or PIDParams()).as_array()
        self._c = np.zeros((lanes, N_CSTATE))
        self._out = np.zeros(lanes, np.float32)

    def __call__(self, obs: np.ndarray, start: np.ndarray) -> np.ndarray:
        self._fn(self._c, self._g, np.ascontiguousarray(obs, np.float32), np.asarray(start, np.bool_), self._out)
        return self._out.reshape(-1, 1).copy()


def _pid_params(pol: Policy):
    """The PID's parameters if ``pol`` is the reference PID (:class:`baselines.PIDPolicy`), else None."""
    from baselines import PIDPolicy

    return pol.act.params if type(pol.act) is PIDPolicy else None


# ---- flying the landings --------------------------------------------------------------------
def _plan(landings: int, seed: int, include_test: bool) -> list[str | None]:
    """Each landing's fixed scenario (a test scenario's name) or None (drawn by the env), by index."""
    if not include_test:
        return [None] * landings
    rng = np.random.default_rng([int(seed), _TEST_KEY])
    pick = rng.random(landings) < TEST_SHARE
    which = rng.integers(len(SCENARIOS), size=landings)
    return [SCENARIOS[int(w)].name if p else None for p, w in zip(pick, which, strict=True)]


class _Lane:
    """One sub-env's recording buffers (grown by doubling)."""

    def __init__(self, dim: int, cap: int = 1024):
        self.obs = np.zeros((cap, dim), np.float32)
        self.act = np.zeros(cap, np.float32)
        self.rew = np.zeros(cap, np.float64)
        self.t = 0

    def reserve(self) -> None:
        if self.t + 1 >= self.act.shape[0]:
            cap = 2 * self.act.shape[0]
            self.obs = np.resize(self.obs, (cap, self.obs.shape[1]))
            self.act = np.resize(self.act, cap)
            self.rew = np.resize(self.rew, cap)


def fly_landings(
    policy: str | Policy | Any = "pid",
    landings: int = 1,
    seed: int = 0,
    n_envs: int = DEFAULT_N_ENVS,
    split: str | None = None,
    include_test: bool = False,
    env: str | None = None,
    progress: bool = False,
) -> Iterator[Landing]:
    """Fly ``landings`` landings of ``policy`` (see the module docstring); yields each
    :class:`Landing` when it ends (in the order they end; ``Landing.index`` is its place)."""
    landings = check_count("landings", landings)
    n_envs = check_count("n_envs", n_envs)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    pol = resolve_policy(policy, env)
    version = int(pol.env[1:])
    split_name = resolve_split(split, version, include_test)
    n = min(n_envs, landings)
    plan = _plan(landings, int(seed), include_test)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=landings, desc=f"brake dataset {pol.name}", unit="landing", file=sys.stderr)
    try:
        fast = pol.action_mode == "direct" and not pol.env_kwargs.get("health_obs")
        if fast and (pol.act_batch is not None or _pid_params(pol) is not None):
            flown = _fly_vector(pol, landings, int(seed), n, split_name, plan, version)
        else:
            flown = _fly_single(pol, policy, env, landings, int(seed), n, split_name, plan)
        for land in flown:
            if bar is not None:
                bar.update(1)
            yield land
    finally:
        if bar is not None:
            bar.close()


_TEST_NAMES = frozenset(s.name for s in SCENARIOS)


def _flags(scenario: str, split_name: str) -> tuple[bool, bool]:
    """(on a test scenario, held out by the split) for the scenario a landing flew."""
    if scenario not in _TEST_NAMES:
        return False, False  # (a drawn training scenario: never held out)
    from brake_env.params import get_scenario

    return True, get_split(split_name).is_held_out(get_scenario(scenario))


def _env_kwargs(pol: Policy, split_name: str) -> dict[str, Any]:
    """The env's keyword arguments: the policy's observation settings, its plant options and the split."""
    from .envs import PLANT_OPTIONS

    kw: dict[str, Any] = {"split": split_name}
    if pol.env_kwargs.get("history") is not None:
        kw["history"] = int(pol.env_kwargs["history"])
    kw.update({k: pol.env_kwargs[k] for k in PLANT_OPTIONS if pol.env_kwargs.get(k) is not None})
    return kw


def _fly_vector(pol: Policy, landings: int, seed: int, n: int, split_name: str, plan, version: int):
    from gymnasium.vector import AutoresetMode

    from brake_env.vector import AircraftBrakeVectorEnv

    venv = AircraftBrakeVectorEnv(
        n, autoreset_mode=AutoresetMode.DISABLED, version=version, **_env_kwargs(pol, split_name)
    )
    act_batch: Callable[[np.ndarray, np.ndarray], np.ndarray]
    act_batch = BatchPID(n, _pid_params(pol)) if pol.act_batch is None else pol.act_batch
    try:
        quota = [len(range(i, landings, n)) for i in range(n)]
        flown = [0] * n
        venv.reset(seed=seed, options={"scenario": [plan[i] for i in range(n)]} if any(plan[:n]) else None)
        dim = venv.single_observation_space.shape[0]
        lanes = [_Lane(dim) for _ in range(n)]
        obs = venv.observations()
        for i in range(n):
            lanes[i].obs[0] = obs[i]
        start = np.ones(n, dtype=bool)
        live = np.ones(n, dtype=bool)
        while live.any():
            a = np.asarray(act_batch(obs, start), dtype=np.float32).reshape(n)
            a = np.clip(a, -1.0, 1.0)  # (what the env applies; NaN is refused by the env)
            ended, end_infos, _, _, _ = venv.step_core(a)
            obs = venv.observations()
            idx = np.flatnonzero(live)
            rew = venv.reward
            for i in idx.tolist():
                ln = lanes[i]
                ln.reserve()
                t = ln.t
                ln.act[t] = a[i]
                ln.rew[t] = rew[i]
                ln.obs[t + 1] = obs[i]
                ln.t = t + 1
            start[:] = False
            if not ended:
                continue
            again, scen = [], [None] * n
            for i, info in zip(ended, end_infos, strict=True):
                j = flown[i] * n + i
                yield _landing_of(lanes[i], info, j, i, seed, flown[i], plan[j], split_name)
                flown[i] += 1
                if flown[i] < quota[i]:
                    again.append(i)
                    scen[i] = plan[flown[i] * n + i]
                else:
                    venv.park(i)
                    live[i] = False
            if again:
                mask = np.zeros(n, dtype=bool)
                mask[again] = True
                opts: dict[str, Any] = {"reset_mask": mask}
                if any(scen[i] is not None for i in again):
                    opts["scenario"] = scen
                venv.reset_core(None, opts)
                obs = venv.observations()
                for i in again:
                    lanes[i].t = 0
                    lanes[i].obs[0] = obs[i]
                start[again] = True
    finally:
        venv.close()


def _landing_of(lane: _Lane, info: dict, j: int, i: int, seed: int, k: int, scenario, split_name) -> Landing:
    T = lane.t
    reason = info["end_reason"]
    term = np.zeros(T, dtype=bool)
    trunc = np.zeros(T, dtype=bool)
    if reason == K.STATUS_NAMES[K.TIME_LIMIT]:
        trunc[-1] = True
    else:
        term[-1] = True
    test, held = _flags(info["landing"]["scenario"], split_name)
    return Landing(
        index=j,
        sub_env=i,
        campaign_seed=seed + i,
        campaign_landing=k,
        observations=lane.obs[: T + 1].copy(),
        actions=lane.act[:T].reshape(T, 1).copy(),
        rewards=lane.rew[:T].copy(),
        terminations=term,
        truncations=trunc,
        summary=info["landing"],
        brake_state=info["brake_state"],
        test_scenario=test,
        held_out=held,
        scenario_option=scenario,
    )


def _fly_single(pol: Policy, spec, env, landings: int, seed: int, n: int, split_name: str, plan):
    """Single envs (the policy's own: action-mode wrappers, the HUMS) in lockstep; one policy copy
    per sub-env unless it acts in batches."""
    kw = _env_kwargs(pol, split_name)
    envs = [pol.make_env(**kw) for _ in range(n)]
    if pol.act_batch is None:  # stateful one-landing policies (the PID variants): one per sub-env
        if not isinstance(spec, str):
            raise ValueError(
                f"policy {pol.name!r} acts on one landing at a time: give it by name (a spec string), "
                "so that each sub-env gets its own copy"
            )
        pols = [pol] + [resolve_policy(spec, env) for _ in range(n - 1)]
    try:
        quota = [len(range(i, landings, n)) for i in range(n)]
        flown = [0] * n
        dim = envs[0].observation_space.shape[0]
        lanes = [_Lane(dim) for _ in range(n)]
        obs = np.zeros((n, dim), np.float32)
        for i, e in enumerate(envs):
            o, _ = e.reset(seed=seed + i, options=None if plan[i] is None else {"scenario": plan[i]})
            obs[i] = o
            lanes[i].obs[0] = o
            if pol.act_batch is None:
                pols[i].reset()
        start = np.ones(n, dtype=bool)
        live = list(range(n))
        while live:
            if pol.act_batch is not None:
                a = np.asarray(pol.act_batch(obs, start), dtype=np.float32).reshape(n, -1)
            else:
                a = np.zeros((n, 1), np.float32)
                for i in live:
                    a[i] = np.asarray(pols[i](obs[i]), dtype=np.float32).reshape(-1)[:1]
            start[:] = False
            for i in list(live):
                ai = np.clip(a[i], envs[i].action_space.low, envs[i].action_space.high)
                o, r, te, tr, info = envs[i].step(ai)
                ln = lanes[i]
                ln.reserve()
                if ln.act.ndim == 1 and ai.shape[0] != 1:
                    raise ValueError(f"brake dataset records one action per step, got shape {ai.shape}")
                ln.act[ln.t] = ai[0]
                ln.rew[ln.t] = r
                ln.obs[ln.t + 1] = o
                ln.t += 1
                obs[i] = o
                if not (te or tr):
                    continue
                j = flown[i] * n + i
                yield _landing_of(ln, info, j, i, seed, flown[i], plan[j], split_name)
                flown[i] += 1
                if flown[i] < quota[i]:
                    sc = plan[flown[i] * n + i]
                    o, _ = envs[i].reset(options=None if sc is None else {"scenario": sc})
                    ln.t = 0
                    ln.obs[0] = o
                    obs[i] = o
                    start[i] = True
                    if pol.act_batch is None:
                        pols[i].reset()
                else:
                    live.remove(i)
    finally:
        for e in envs:
            e.close()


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


# ---- replay -------------------------------------------------------------------------------------
def replay_landing(dataset, episode_id: int, actions: bool = True) -> dict[str, Any]:
    """Fly episode ``episode_id`` of a ``brake dataset`` dataset again in a single env (the
    dataset's, :func:`train.envs.make_env` of its metadata): its campaign
    (``reset(seed=campaign_seed)`` then ``reset()`` per landing, the dataset's actions, or the
    recorded policy's with ``actions=False``) up to that landing; returns its return, actions
    and observations. With the dataset's actions they equal the dataset's bit for bit; with the
    policy too for the PID and other policies that act on each lane alone (an SB3 or TorchScript
    network may round a batch of observations differently from one, and the landing then drifts)."""
    meta = dataset.storage.metadata["brake"]
    em = next(iter(dataset.storage.get_episode_metadata([episode_id])))
    n = int(meta["n_envs"])
    from .envs import make_env

    # the recorded env: Minari's env_spec, under the policy's action-mode and health wrappers if any
    env = make_env(meta["action_mode"], meta["env"], health_obs=bool(meta["health_obs"]), **meta["env_kwargs"])
    pol = None if actions else resolve_policy(meta["policy"], meta["env"])
    try:
        out: dict[str, Any] = {}
        for k in range(int(em["campaign_landing"]) + 1):
            j = k * n + int(em["sub_env"])
            ep_meta = next(iter(dataset.storage.get_episode_metadata([j])))
            sc = ep_meta.get("scenario_option")
            opts = None if sc is None else {"scenario": sc}
            o, _ = env.reset(seed=int(em["campaign_seed"]), options=opts) if k == 0 else env.reset(options=opts)
            ep = next(iter(dataset.iterate_episodes([j]))) if actions or k == int(em["campaign_landing"]) else None
            if pol is not None:
                pol.reset()
            obs, acts, ret, t = [o], [], 0.0, 0
            while True:
                a = ep.actions[t] if actions else np.clip(np.asarray(pol(o), np.float32).reshape(1), -1.0, 1.0)
                o, r, te, tr, _ = env.step(a)
                acts.append(np.asarray(a, np.float32).reshape(1))
                obs.append(o)
                ret += r
                t += 1
                if te or tr:
                    break
            out = {"return": ret, "actions": np.stack(acts), "observations": np.stack(obs), "steps": t}
        return out
    finally:
        env.close()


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
