"""The landings of ``brake dataset``: flown the way ``brake train`` draws them, on brakes and tires
that wear from landing to landing, batched where the policy allows, each recorded step by step
(:class:`Landing`); see :mod:`train.dataset`."""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from brake_env import kernels as K
from brake_env.files import jsonable
from brake_env.params import SCENARIOS
from brake_env.splits import SPLITS, get_split

from ..policies import Policy, as_policy, load_policy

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
    from ..envs import PLANT_OPTIONS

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
    from ..envs import make_env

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
