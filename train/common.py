"""Shared helpers of the command-line tools: env factories, policies, table output."""

from __future__ import annotations

import argparse
import csv
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np

from brake_env import ENV_IDS, cli
from brake_env.files import atomic_open, write_json

ACTION_MODES = ("direct", "slip", "residual")
ENV_VERSIONS = tuple(ENV_IDS)
DEFAULT_ENV = "v1"
"""The env version the tools train and evaluate on unless told (``--env v0`` for v0 results)."""


def check_env_version(env: str) -> str:
    if env not in ENV_IDS:
        raise ValueError(f"unknown env version {env!r}; expected one of {ENV_VERSIONS}")
    return env


def make_env(
    action_mode: str = "direct",
    env: str = DEFAULT_ENV,
    health_obs: bool = False,
    brake_age: dict | None = None,
    **env_kwargs,
) -> gym.Env:
    """The registered env of version ``env`` (``"v0"`` or ``"v1"``), optionally under a PID
    action-mode wrapper; ``brake_age`` (``RandomBrakeAge`` arguments) trains on brakes of every
    age, ``health_obs`` appends the HUMS monitor's [RUL, mu_b estimate] to the observation
    (``HUMSWrapper(health_obs=True)``, outermost)."""
    import warnings

    from baselines import ResidualPIDWrapper, SlipReferenceWrapper
    from brake_env.wrappers import RandomBrakeAge

    if action_mode not in ACTION_MODES:
        raise ValueError(f"unknown action mode {action_mode!r}; expected one of {ACTION_MODES}")
    check_env_version(env)
    with warnings.catch_warnings():  # v0 on purpose: not "out of date"
        warnings.filterwarnings("ignore", message=".*is out of date")
        env = gym.make(ENV_IDS[env], **env_kwargs)
    if brake_age is not None:
        env = RandomBrakeAge(env, **brake_age)
    if action_mode == "slip":
        env = SlipReferenceWrapper(env)
    elif action_mode == "residual":
        env = ResidualPIDWrapper(env)
    if health_obs:
        from monitor.wrappers import HUMSWrapper

        env = HUMSWrapper(env, health_obs=True)
    return env


SBX_ALGOS = {"SBX-SAC": "SAC", "SBX-TQC": "TQC", "SBX-CROSSQ": "CrossQ", "SBX-PPO": "PPO"}
"""SBX's algorithms (``sbx-rl``: SB3's algorithms in JAX, the same API; the ``[sbx]`` extra) by the
kit's name: its class in the ``sbx`` package."""
SB3_ALGOS = ("PPO", "SAC", "TD3", "A2C", "DDPG", "RECURRENTPPO", "TQC", *SBX_ALGOS)
"""The Stable-Baselines3 (``sb3-contrib``: RecurrentPPO, TQC; SBX: ``SBX-*``) algorithms the tools
train and load, upper-cased as the tools spell them (:func:`canonical_algo`)."""
CONTRIB_ALGOS = {"RECURRENTPPO": "RecurrentPPO", "TQC": "TQC"}
RECURRENT_ALGOS = ("RECURRENTPPO",)
OFF_POLICY_ALGOS = ("SAC", "TD3", "DDPG", "TQC", "SBX-SAC", "SBX-TQC", "SBX-CROSSQ")
ROLLOUT_ALGOS = ("PPO", "RECURRENTPPO", "SBX-PPO")
"""The PPO family: ``brake train`` picks their rollout length and minibatch from ``n_envs``."""
SBX_EXTRA = "pip install 'aircraft-brake-gym[sbx]'"


def canonical_algo(algo: str) -> str:
    """An algorithm name as the tools spell it: upper case, ``_`` read as ``-`` (``sbx_sac``,
    ``sbx-sac`` and ``SBX-SAC`` are one algorithm); not checked (see :func:`algo_class`)."""
    return str(algo).strip().upper().replace("_", "-")


def is_sbx_model(model: Any) -> bool:
    """Whether ``model`` is an SBX (JAX) algorithm, not a PyTorch one."""
    return type(model).__module__.split(".")[0] == "sbx"


def algo_class(algo: str):
    """The SB3 / sb3-contrib / SBX class of an algorithm name (any case, ``_`` or ``-``);
    ``ValueError`` if unknown, or naming the extra to install if its package is missing."""
    name = canonical_algo(algo)
    if name not in SB3_ALGOS:
        raise ValueError(f"unknown SB3 algorithm {algo!r}; expected one of {SB3_ALGOS}")
    if name in SBX_ALGOS:
        try:
            import sbx
        except ImportError:
            raise ValueError(f"{name} needs SBX (sbx-rl, JAX): {SBX_EXTRA}") from None
        return getattr(sbx, SBX_ALGOS[name])
    if name in CONTRIB_ALGOS:
        try:
            import sb3_contrib
        except ImportError:  # pragma: no cover - sb3-contrib is in the [train] extra
            raise ValueError(f"{algo} needs sb3-contrib: pip install 'aircraft-brake-gym[train]'") from None
        return getattr(sb3_contrib, CONTRIB_ALGOS[name])
    import stable_baselines3 as sb3

    return getattr(sb3, name)


def policy_name(algo: str) -> str:
    """The SB3 policy class name the tools use for ``algo`` (an LSTM one for recurrent algorithms)."""
    return "MlpLstmPolicy" if canonical_algo(algo) in RECURRENT_ALGOS else "MlpPolicy"


def sb3_actor(model, normalize, recurrent: bool):
    """``(act, act_batch, reset)`` of an SB3 model: deterministic actions on normalized observations.

    ``act(obs)`` acts in one env, ``act_batch(obs, episode_start)`` in K envs at once (a bool array
    of the lanes whose landing starts now); a recurrent model keeps its LSTM state between calls
    and ``reset()`` (called at every landing start) clears that of ``act``. An SBX (JAX) model acts
    through its own ``predict`` (deterministic), without the PyTorch shortcuts and thread toggle.
    """
    import torch as th

    jax_model = is_sbx_model(model)
    mem: dict[str, Any] = {"one": None, "batch": None}
    pol = getattr(model, "policy", None)
    if pol is not None and hasattr(pol, "set_training_mode"):
        # evaluation only: eval mode once, then predict's per-call switch (a recursive walk over the
        # torch modules, a third of a small network's prediction time) has nothing left to do
        pol.set_training_mode(False)
        pol.set_training_mode = lambda mode: None

    def reset() -> None:
        mem["one"] = None

    def act(o):
        if not recurrent:
            return model.predict(normalize(o), deterministic=True)[0]
        start = np.array([mem["one"] is None])
        a, mem["one"] = model.predict(normalize(o), state=mem["one"], episode_start=start, deterministic=True)
        return a

    mean = None if recurrent or jax_model else checked_mean(model)

    def one_thread(fn):
        """``fn`` with PyTorch on one thread for the call. A policy network is far too small to
        share among threads, and PyTorch shares numba's OpenMP runtime (one libgomp in the
        process): with ``OMP_WAIT_POLICY=PASSIVE`` (what the kit's programs set for numba's
        threads, :func:`brake_env.threads.configure_threads`, and what a script mixing the threaded
        vector env with PyTorch should set) each operation would wake a sleeping thread, a 64-row
        prediction taking 400 us instead of 58 us. The actions are the same on any number of
        threads (checked for the shipped MLP and LSTM models, 1 to 1024 rows); the toggle costs
        0.3 us. A JAX model's threads are XLA's: ``fn`` as it is."""
        if jax_model:
            return fn

        def call(*args):
            before = th.get_num_threads()
            if before == 1:
                return fn(*args)
            th.set_num_threads(1)
            try:
                return fn(*args)
            finally:
                th.set_num_threads(before)

        return call

    def act_batch(o, episode_start):
        if not recurrent:
            x = normalize(o)
            a = None if mean is None else mean(x)
            return a if a is not None else model.predict(x, deterministic=True)[0]
        state = mem["batch"]
        if state is not None and state[0].shape[1] != len(o):  # another number of lanes: fresh states
            state = None
        a, mem["batch"] = model.predict(
            normalize(o), state=state, episode_start=np.asarray(episode_start, bool), deterministic=True
        )
        return a

    return one_thread(act), one_thread(act_batch), reset


def checked_mean(model) -> Callable[[np.ndarray], np.ndarray | None] | None:
    """The shortcut of :func:`_gaussian_mean`, trusted once it gave ``predict``'s deterministic
    actions bit for bit on its first batch: a function of normalized observations that returns the
    actions, or None (for that batch and every later one) where the first batch differed; None
    for a model without the shortcut. Used by :func:`sb3_actor` and the validation passes."""
    mean = _gaussian_mean(model)
    if mean is None:
        return None
    ok: list[bool | None] = [None]

    def act(x: np.ndarray) -> np.ndarray | None:
        if ok[0] is False:
            return None
        a = mean(x)
        if ok[0] is None:
            ok[0] = bool(np.array_equal(a, model.predict(x, deterministic=True)[0]))
        return a if ok[0] else None

    return act


def _gaussian_mean(model):
    """For an actor-critic policy with a Gaussian action distribution (PPO, A2C on a Box): its
    deterministic action as ``predict`` computes it (the same layers on the same tensors, the mean
    clipped to the action space) without building the distribution objects, half of a small
    network's prediction time; None for other policies. :func:`checked_mean` checks it against
    ``predict`` on its first batch."""
    import torch as th
    from gymnasium import spaces
    from stable_baselines3.common.distributions import DiagGaussianDistribution
    from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel

    pol = getattr(model, "policy", None)
    if not (
        isinstance(pol, ActorCriticPolicy)
        and type(pol).get_distribution is ActorCriticPolicy.get_distribution
        and isinstance(pol.action_dist, DiagGaussianDistribution)
        and isinstance(pol.action_space, spaces.Box)
        and not pol.squash_output
    ):
        return None
    low, high = pol.action_space.low, pol.action_space.high
    layers = _plain_layers(pol)

    def mean(obs: np.ndarray) -> np.ndarray:
        with th.no_grad():
            t, _ = pol.obs_to_tensor(obs)
            if layers is not None:  # the same ATen operations, without the modules' call machinery
                a = t.float()
                for f, args in layers:
                    a = f(a, *args)
            else:
                features = BaseModel.extract_features(pol, t, pol.pi_features_extractor)
                a = pol.action_net(pol.mlp_extractor.forward_actor(features))
        return np.clip(a.cpu().numpy().reshape((-1, *pol.action_space.shape)), low, high)

    return mean


def _plain_layers(pol):
    """The actor of an MLP policy on a flat Box observation as (function, arguments) pairs: the flatten
    extractor (nothing to do on a 2-D batch), the policy net's linear layers and activations, the
    action net; None for anything else (then the modules run as they are)."""
    import torch as th
    from gymnasium import spaces
    from stable_baselines3.common.torch_layers import FlattenExtractor

    acts = {th.nn.Tanh: th.tanh, th.nn.ReLU: th.relu}
    net = getattr(getattr(pol, "mlp_extractor", None), "policy_net", None)
    if not (
        isinstance(pol.pi_features_extractor, FlattenExtractor)
        and isinstance(pol.observation_space, spaces.Box)
        and len(pol.observation_space.shape) == 1
        and isinstance(net, th.nn.Sequential)
        and isinstance(pol.action_net, th.nn.Linear)
    ):
        return None
    out = []
    for m in [*net, pol.action_net]:
        if type(m) is th.nn.Linear:
            out.append((th.nn.functional.linear, (m.weight, m.bias)))
        elif type(m) in acts:
            out.append((acts[type(m)], ()))
        else:
            return None
    return out


BUILTIN_POLICIES = ("pid", "pid-adaptive", "zero", "full", "random")


@dataclass
class Policy:
    """A controller for the tools: ``policy(obs) -> action`` plus what it needs to run correctly.

    Attributes:
        name: the spec it was loaded from (``pid``, ``random``, a model path, ...).
        action_mode: the env action mode it acts in (``direct``, ``slip``, ``residual``).
        act: the action function.
        reset: called at the start of every landing (the PID clears its state).
        model: the SB3 model, for batched predictions (None for the built-in policies).
        normalize: the observation normalization the model was trained with (identity if none).
        normalization_file: where that normalization came from (None if none).
        env: the env version it acts in (``"v0"``, ``"v1"``; a model's from its metadata).
        env_kwargs: the env arguments it was trained with that shape its observation (``history``,
            ``health_obs``).
        act_batch: ``act_batch(obs, episode_start)`` for K envs at once (SB3 models; None otherwise).
    """

    name: str
    action_mode: str
    act: Callable[[np.ndarray], np.ndarray]
    reset: Callable[[], None] = lambda: None
    model: Any = None
    normalize: Callable[[np.ndarray], np.ndarray] = np.asarray
    normalization_file: Path | None = None
    env: str = DEFAULT_ENV
    env_kwargs: dict = None  # type: ignore[assignment]
    act_batch: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        if self.env_kwargs is None:
            self.env_kwargs = {}

    def make_env(self, **kwargs) -> gym.Env:
        """The env this policy acts in: its version, action mode and observation settings."""
        return make_env(self.action_mode, self.env, **{**self.env_kwargs, **kwargs})

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.act(obs)


def load_policy(
    spec: str,
    algo: str | None = None,
    seed: int = 0,
    action_mode: str | None = None,
    vecnormalize: str | Path | None = None,
    env: str | None = None,
) -> Policy:
    """The policy ``pid``, ``pid-adaptive`` (the PID with a peak-seeking slip reference,
    :mod:`baselines.adaptive`), ``zero`` (brake released), ``full``, ``random``, an SB3 model ``.zip``
    or its folder, a TorchScript/ONNX file or ``module:callable``.

    For a model trained by ``brake train``, the algorithm, action mode and observation
    normalization come from its metadata (``model.json`` beside the ``.zip``); an explicit
    ``algo``/``action_mode``/``vecnormalize`` that contradicts it raises ``ValueError``. The
    normalization file is used only when the metadata says the model was trained with one; it
    is looked for beside the model (``vecnormalize.pkl``, brake-train and SB3) and in the
    model's sub-folders (RL Zoo's ``<env-id>/vecnormalize.pkl``), or given as ``vecnormalize``.
    A model without metadata (RL Zoo, plain SB3) needs ``algo`` and ``action_mode``; a
    normalization file found for it is applied and named in :attr:`Policy.normalization_file`.
    A folder is searched for its model (:func:`_model_in_folder`: the kit's, an RL Zoo run folder, a
    huggingface_sb3 repository; ``vec_normalize.pkl`` is huggingface_sb3's name for the statistics).
    ``module:attr`` (or ``file.py:attr``) is a Python callable or object, ``.pt``/``.ts`` a
    TorchScript and ``.onnx`` an ONNX file mapping an observation batch to actions
    (:mod:`train.external`). The PID acts in the direct mode only. ``env`` is the env version (default: a model's
    metadata, ``"v0"`` for a model without it, else ``"v1"``); one that contradicts the
    metadata raises ``ValueError``.
    """
    if env is not None:
        check_env_version(env)
    if action_mode is not None and action_mode not in ACTION_MODES:
        raise ValueError(f"unknown action mode {action_mode!r}; expected one of {ACTION_MODES}")
    if spec in BUILTIN_POLICIES:
        if vecnormalize is not None:
            raise ValueError(f"--vecnormalize applies to SB3 models, not to the {spec!r} policy")
        if spec in ("pid", "pid-adaptive"):
            from baselines import PeakSeekingPolicy, PIDPolicy

            if action_mode not in (None, "direct"):
                raise ValueError("the PID outputs the servo current: it runs in the direct action mode only")
            p = PIDPolicy() if spec == "pid" else PeakSeekingPolicy()
            return Policy(spec, "direct", p, p.reset, env=env or DEFAULT_ENV)
        mode = action_mode or "direct"
        e = env or DEFAULT_ENV
        if spec == "zero":
            return Policy(spec, mode, lambda o: np.full(1, -1.0, np.float32), env=e)
        if spec == "full":
            return Policy(spec, mode, lambda o: np.ones(1, np.float32), env=e)
        rng = np.random.default_rng(seed)
        return Policy(spec, mode, lambda o: rng.uniform(-1, 1, 1).astype(np.float32), env=e)
    from . import external

    path = Path(spec)
    if external.is_callable_spec(spec) and not path.exists():
        if vecnormalize is not None:
            raise ValueError(f"--vecnormalize applies to SB3 models, not to the policy {spec!r}")
        return _callable_policy(spec, action_mode, env)
    if path.suffix in external.FILE_SUFFIXES:
        if vecnormalize is not None:
            raise ValueError(
                f"--vecnormalize applies to SB3 models, not to {spec!r} (export it with the normalization)"
            )
        return _file_policy(path, action_mode, env)
    if path.is_dir():
        path, algo, action_mode, env, zoo_kwargs = _model_in_folder(path, algo, action_mode, env)
        if path.suffix == ".zip" and path.is_file():
            return _load_sb3(path, algo, action_mode, vecnormalize, env, zoo_kwargs)
    if not path.exists() and (path.suffix == ".zip" or len(path.parts) > 1):
        raise ValueError(f"policy {spec!r}: no such file or folder")
    if path.suffix == ".zip" and not path.is_file():
        raise ValueError(f"policy {spec!r}: not a file")
    if path.suffix != ".zip" or not path.is_file():
        raise ValueError(
            f"unknown policy {spec!r}: use {', '.join(BUILTIN_POLICIES)}, an SB3 model .zip or its folder, "
            "a TorchScript/ONNX file (.pt, .ts, .onnx) or module:callable"
        )
    return _load_sb3(path, algo, action_mode, vecnormalize, env)


def _batch_policy(
    name: str,
    fn: Callable[[np.ndarray], Any],
    action_mode: str,
    env: str,
    reset: Callable | None = None,
    masked: bool = False,
    env_kwargs: dict | None = None,
) -> Policy:
    """A Policy of a batch function (:mod:`train.external`'s contract): ``act`` on one observation,
    ``act_batch`` on K lanes unless ``reset`` takes no mask (then one landing at a time)."""
    from .external import checked_batch

    batch = checked_batch(name, fn)

    def act(o):
        return batch(o)[0]

    if reset is None:
        return Policy(name, action_mode, act, env=env, env_kwargs=env_kwargs, act_batch=lambda o, start: batch(o))
    if not masked:
        return Policy(name, action_mode, act, reset, env=env, env_kwargs=env_kwargs)

    def act_batch(o, start):
        start = np.asarray(start, bool)
        if start.any():
            reset(start)
        return batch(o)

    return Policy(
        name, action_mode, act, lambda: reset(np.ones(1, bool)), env=env, env_kwargs=env_kwargs, act_batch=act_batch
    )


def as_policy(obj: Any, action_mode: str | None = None, env: str | None = None, name: str | None = None) -> Policy:
    """A Python callable or object (:mod:`train.external`'s rule, without the import) as a Policy;
    a :class:`Policy` is returned as it is."""
    from . import external

    if isinstance(obj, Policy):
        return obj
    label = name or getattr(obj, "__name__", type(obj).__name__)
    if not (callable(getattr(obj, "predict", None)) or callable(obj)):
        raise ValueError(f"policy {label!r}: neither callable nor has a predict(obs) method")
    mode = external.option(label, obj, None, "action_mode", action_mode, ACTION_MODES, "direct")
    e = external.option(label, obj, None, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    fn, reset, masked = external.hooks(label, obj)
    return _batch_policy(label, fn, mode, e, reset, masked)


def no_log_folder(model) -> None:
    """Give an SB3 model without a TensorBoard log a logger with no outputs: SB3's own default
    (``logger.configure(None)`` at every ``learn``) makes an empty ``/tmp/SB3-<date>`` folder each
    time. The values it records are the same; with a TensorBoard log SB3's logger is kept."""
    if getattr(model, "tensorboard_log", None) is None:
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))


def _callable_policy(spec: str, action_mode: str | None, env: str | None) -> Policy:
    """A ``module:attr`` policy (see :mod:`train.external` for the rule)."""
    from . import external

    obj, module = external.resolve(spec)
    mode = external.option(spec, obj, module, "action_mode", action_mode, ACTION_MODES, "direct")
    e = external.option(spec, obj, module, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    fn, reset, masked = external.hooks(spec, obj)
    return _batch_policy(spec, fn, mode, e, reset, masked)


TRAINING_LOCK_OPTIONS = ("lock_min_speed", "lock_slip")
"""Env arguments of the lock criterion that only the training envs take (``brake train --lock-min-speed``,
``--lock-slip``): the validation, the edge set and every evaluation keep the task's criterion."""

SIM_OPTIONS = ("current_rise_rate", "lock_penalty_per_speed", *TRAINING_LOCK_OPTIONS)
"""The numeric :class:`~brake_env.params.SimulationParams` fields a training run (flag, config ``env_kwargs``,
settings) may set."""

PLANT_OPTIONS = ("current_rise_rate",)
"""Env arguments that change what a model's actions do (its output path, not only its reward): recorded in
``model.json`` by ``brake train`` and applied wherever the model is evaluated."""


def check_history(value: Any, where: str) -> int | None:
    """A model's or a configuration's observation ``history``: None (unset) or an integer in [1,
    :data:`brake_env.env.MAX_HISTORY`]; ``ValueError`` starting with ``where`` (``"x.json:"``)
    otherwise."""
    from brake_env.env import MAX_HISTORY

    if value is not None and (isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_HISTORY):
        raise ValueError(f"{where} history must be an integer in [1, {MAX_HISTORY}], got {value!r}")
    return value


def _plant_options(meta: dict, where: str) -> dict[str, Any]:
    """The :data:`PLANT_OPTIONS` a model's metadata (or a config's ``env_kwargs``) sets, checked
    (an error message starts with ``where``)."""
    from brake_env.params import check_sim_option

    out = {}
    for key in PLANT_OPTIONS:
        try:
            value = check_sim_option(key, meta.get(key))
        except ValueError as exc:
            raise ValueError(f"{where} {exc}") from None
        if value is not None:
            out[key] = value
    return out


def _meta_env_kwargs(meta: dict, where: str) -> dict[str, Any]:
    """The env arguments a policy's metadata (an SB3 model's ``model.json``, a TorchScript/ONNX
    file's ``<file>.json``) sets, each checked: ``history``, ``health_obs``, the :data:`PLANT_OPTIONS`."""
    out: dict[str, Any] = {}
    hist = check_history(meta.get("history"), where)
    if hist is not None:
        out["history"] = hist
    health = meta.get("health_obs", False)
    if not isinstance(health, bool):
        raise ValueError(f"{where} 'health_obs' must be true or false, got {health!r}")
    if health:
        out["health_obs"] = True
    out.update(_plant_options(meta, where))
    return out


def _file_policy(path: Path, action_mode: str | None, env: str | None) -> Policy:
    """A TorchScript or ONNX policy file, its settings from ``<file>.json`` beside it if there is one."""
    from brake_env.files import read_json_file

    from . import external

    fn = external.file_function(path)
    side = path.with_name(path.name + ".json")
    meta = read_json_file(side, "policy metadata") if side.is_file() else {}
    if not isinstance(meta, dict):
        raise ValueError(f"policy metadata {side} is not a JSON object")
    env_kwargs = _meta_env_kwargs(meta, f"{side}:")
    declared = SimpleNamespace(**{k: meta[k] for k in ("action_mode", "env") if k in meta})
    mode = external.option(str(path), declared, None, "action_mode", action_mode, ACTION_MODES, "direct")
    e = external.option(str(path), declared, None, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    return _batch_policy(str(path), fn, mode, e, env_kwargs=env_kwargs)


def _model_in_folder(
    folder: Path, algo: str | None, action_mode: str | None, env: str | None
) -> tuple[Path, str | None, str | None, str | None, dict[str, Any]]:
    """The SB3 model in a folder: the kit's (one ``.zip``), an RL Zoo run folder
    (``<algo>/<env-id>_<n>/<env-id>.zip``, ``<env-id>/config.yml``) or a huggingface_sb3 repository
    (``<algo>-<env-id>.zip``, ``vec_normalize.pkl``, ``config.yml``); the action mode is the RL Zoo
    config's ``env_wrapper`` (none: direct; no config: give it), the env arguments that shape the
    observation or the plant (``history``, :data:`PLANT_OPTIONS`) its ``env_kwargs``; returns (model,
    algo, action mode, env, env arguments) with what the layout tells filled in where not given."""
    zips = sorted(folder.glob("*.zip"))
    m = re.fullmatch(r"(.+)_\d+", folder.name)
    zoo_id = m.group(1) if m else None
    pick = [z for z in zips if z.stem == zoo_id] if zoo_id else []
    if not pick:
        plain = [z for z in zips if z.stem != "best_model" and not z.stem.startswith("rl_model_")]
        pick = plain if len(plain) == 1 else [z for z in zips if z.stem == "best_model"] if not plain else plain
    if len(pick) != 1:
        found = [z.name for z in zips] or "none"
        raise ValueError(f"policy folder {folder}: cannot tell which model to load (.zip files: {found})")
    path = pick[0]
    if read_model_meta(path) is not None:
        return path, algo, action_mode, env, {}
    env_id = zoo_id if pick[0].stem == zoo_id else None
    if zoo_id and algo is None and canonical_algo(folder.parent.name) in SB3_ALGOS:
        algo = folder.parent.name
    if env_id is None:  # huggingface_sb3: <algo>-<env-id>.zip
        head, _, tail = path.stem.partition("-")
        if tail and canonical_algo(head) in SB3_ALGOS:
            algo = algo or head
            env_id = tail
    versions = {v.split("/")[-1]: k for k, v in ENV_IDS.items()}
    if env is None and env_id is not None:
        env = versions.get(env_id.split("/")[-1].replace("brake_env-", ""))
    kwargs: dict[str, Any] = {}
    if env_id is not None:  # RL Zoo: <env-id>/config.yml; its Hub upload: config.yml
        config = folder / env_id / "config.yml" if env_id == zoo_id else folder / "config.yml"
        if action_mode is None:
            action_mode = _zoo_action_mode(config)
        kwargs = _zoo_env_kwargs(config)
    return path, algo, action_mode, env, kwargs


def _zoo_env_kwargs(config: Path) -> dict[str, Any]:
    """The ``env_kwargs`` of an RL Zoo ``config.yml`` that shape the observation or the plant
    (``history``, :data:`PLANT_OPTIONS`), checked; {} without a config. RL Zoo writes its
    hyperparameters as an ``OrderedDict``: a list of ``[key, value]`` pairs, tagged or not; other
    Python tags in it (an activation function, ...) are read as None."""
    import yaml

    if not config.is_file():
        return {}

    class Loader(yaml.SafeLoader):
        pass

    Loader.add_constructor(
        "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
        lambda loader, node: dict(loader.construct_sequence(node, deep=True)[0]),
    )
    Loader.add_multi_constructor("tag:yaml.org,2002:python/", lambda loader, suffix, node: None)
    try:
        doc = yaml.load(config.read_text(errors="replace"), Loader=Loader)  # noqa: S506 (a SafeLoader)
    except (yaml.YAMLError, TypeError, ValueError, IndexError) as exc:
        raise ValueError(f"{config}: not a readable RL Zoo config.yml ({type(exc).__name__}: {exc})") from None
    if isinstance(doc, list) and all(isinstance(p, list) and len(p) == 2 for p in doc):
        doc = {str(k): v for k, v in doc}
    given = doc.get("env_kwargs") if isinstance(doc, dict) else None
    if not isinstance(given, dict):
        return {}
    hist = check_history(given.get("history"), f"{config}: env_kwargs")
    return {**({} if hist is None else {"history": hist}), **_plant_options(given, f"{config}: env_kwargs")}


def _zoo_action_mode(config: Path) -> str | None:
    """The action mode an RL Zoo ``config.yml`` trained in (its ``env_wrapper``); None if there is none."""
    if not config.is_file():
        return None
    text = config.read_text(errors="replace")
    if "SlipReferenceWrapper" in text:
        return "slip"
    if "ResidualPIDWrapper" in text:
        return "residual"
    return "direct"


def read_model_meta(path: Path) -> dict[str, Any] | None:
    """The ``model.json`` metadata beside an SB3 ``.zip`` (None if there is none)."""
    from brake_env.files import read_json_file

    meta_path = path.with_suffix(".json")
    if not meta_path.exists():
        return None
    meta = read_json_file(meta_path, "model metadata")
    if not isinstance(meta, dict):
        raise ValueError(f"model metadata {meta_path} is not a JSON object")
    return meta


def _load_sb3(
    path: Path,
    algo: str | None,
    action_mode: str | None,
    vecnormalize: str | Path | None,
    env: str | None,
    zoo_kwargs: dict[str, Any] | None = None,
) -> Policy:
    import zipfile

    meta = read_model_meta(path)
    env_kwargs: dict[str, Any] = {} if meta is not None else dict(zoo_kwargs or {})
    if meta is not None:
        m_env = meta.get("env", "v0")  # models from before v1 have no "env": they are v0 models
        if m_env not in ENV_IDS:
            raise ValueError(f"{path.with_suffix('.json')}: unknown env version {m_env!r}")
        if env is not None and env != m_env:
            raise ValueError(f"--env {env} contradicts the model's metadata (trained on {m_env})")
        env = m_env
        env_kwargs.update(_meta_env_kwargs(meta, f"{path.with_suffix('.json')}:"))
        m_algo, m_mode, m_norm = meta.get("algo"), meta.get("action_mode"), meta.get("normalize")
        if not isinstance(m_algo, str) or canonical_algo(m_algo) not in SB3_ALGOS:
            raise ValueError(f"{path.with_suffix('.json')}: unknown algorithm {m_algo!r}; expected one of {SB3_ALGOS}")
        if m_mode not in ACTION_MODES:
            raise ValueError(f"{path.with_suffix('.json')}: unknown action mode {m_mode!r}")
        if not isinstance(m_norm, bool):
            raise ValueError(f"{path.with_suffix('.json')}: 'normalize' must be true or false, got {m_norm!r}")
        if algo is not None and canonical_algo(algo) != canonical_algo(m_algo):
            raise ValueError(f"--algo {algo} contradicts the model's metadata (trained with {m_algo})")
        if action_mode is not None and action_mode != m_mode:
            raise ValueError(f"--action-mode {action_mode} contradicts the model's metadata (trained in {m_mode})")
        if vecnormalize is not None and not m_norm:
            raise ValueError("--vecnormalize given, but the model's metadata says it was trained without normalization")
        algo, action_mode = m_algo, m_mode
        norm_file = _find_vecnormalize(path, vecnormalize, required=m_norm) if m_norm else None
    else:
        if algo is None or action_mode is None:
            raise ValueError(
                f"{path} has no metadata ({path.with_suffix('.json').name}): give its algorithm and action mode "
                "(--algo, --action-mode)"
            )
        norm_file = _find_vecnormalize(path, vecnormalize, required=False)
        env = env or DEFAULT_ENV
    algo = canonical_algo(algo)
    cls = algo_class(algo)
    if not zipfile.is_zipfile(path):
        raise ValueError(f"{path} is not a zip file (truncated or not an SB3 model)")
    names: list[str] = []
    try:
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            if "data" not in names:
                raise ValueError(f"{path} is a zip but not an SB3 model (no 'data' entry)")
        model = cls.load(path, device="cpu")
    except ValueError:
        raise
    except Exception as exc:  # SB3 raises many kinds on a corrupt or foreign archive
        # SB3 saves the PyTorch weights as policy.pth; SBX pickles its JAX parameters into data
        hint = ""
        if algo in SBX_ALGOS and "policy.pth" in names:
            hint = f" (it holds PyTorch weights, policy.pth: an SB3 model, not {algo})"
        elif algo not in SBX_ALGOS and "data" in names and "policy.pth" not in names:
            hint = " (no PyTorch weights, policy.pth: an SBX model? give its --algo, e.g. sbx-sac)"
        raise ValueError(f"cannot load {path} as an SB3 {algo} model: {type(exc).__name__}: {exc}{hint}") from None
    e = make_env(action_mode, env, **env_kwargs)
    if model.observation_space.shape != e.observation_space.shape:
        raise ValueError(
            f"{path} expects observations of shape {model.observation_space.shape}, but the {env} {action_mode} "
            f"mode env gives {e.observation_space.shape} (give --env for a model without metadata)"
        )
    normalize = _normalizer(norm_file, e) if norm_file is not None else (lambda o: o)
    act, act_batch, reset = sb3_actor(model, normalize, algo in RECURRENT_ALGOS)
    return Policy(str(path), action_mode, act, reset, model, normalize, norm_file, env, env_kwargs, act_batch)


def _find_vecnormalize(path: Path, given: str | Path | None, required: bool) -> Path | None:
    """The VecNormalize statistics of a model: given, beside it, or in one sub-folder (RL Zoo)."""
    if given is not None:
        g = Path(given)
        if not g.is_file():
            raise ValueError(f"--vecnormalize {g} is not a file")
        return g
    beside = path.with_suffix(".vecnormalize.pkl")
    if beside.is_file():  # NAME.vecnormalize.pkl (several models in one folder)
        return beside
    found = [p for p in (path.with_name("vecnormalize.pkl"), path.with_name("vec_normalize.pkl")) if p.is_file()]
    if len(found) > 1:  # brake-train's and RL Zoo's name, huggingface_sb3's
        raise ValueError(
            f"two normalization files beside {path}: {[str(p) for p in found]}; pick one with --vecnormalize"
        )
    if found:
        return found[0]
    nested = sorted(path.parent.glob("*/vecnormalize.pkl"))
    if len(nested) == 1:
        return nested[0]
    if len(nested) > 1:
        raise ValueError(
            f"several normalization files for {path}: {[str(n) for n in nested]}; pick one with --vecnormalize"
        )
    if required:
        raise ValueError(
            f"{path} was trained with VecNormalize, but no vecnormalize.pkl is beside it or in a sub-folder: "
            "give it with --vecnormalize"
        )
    return None


def _normalizer(file: Path, env: gym.Env) -> Callable[[np.ndarray], np.ndarray]:
    """The observation normalization saved by ``VecNormalize.save`` (SB3's own loader and arithmetic)."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    try:
        vn = VecNormalize.load(str(file), DummyVecEnv([lambda: env]))
    except Exception as exc:
        raise ValueError(f"cannot load the normalization statistics {file}: {type(exc).__name__}: {exc}") from None
    vn.training = False

    def norm(o):
        return vn.normalize_obs(np.asarray(o, np.float32)).astype(np.float32)

    return norm


def write_outputs(
    records: Sequence[dict[str, Any]],
    summary: dict[str, Any],
    json_path: Path | None,
    csv_path: Path | None,
    extra: dict | None = None,
) -> None:
    """The records and summary as JSON, the records as CSV (each file written atomically)."""
    if json_path:
        write_json(json_path, {**(extra or {}), "records": list(records), "summary": summary})
    if csv_path and records:
        write_csv(csv_path, records)


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows of dicts as CSV (the first row's keys are the columns), written atomically; a non-finite
    number is written as the markdown tables print it, ``-`` (:func:`brake_env.cli.csv_value`)."""
    with atomic_open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows({k: cli.csv_value(v) for k, v in r.items()} for r in rows)


markdown_table = cli.markdown_table


def fit_parser(prog: str, doc: str | None, what: str) -> argparse.ArgumentParser:
    """The parser of a fit script that writes one shipped file: ``--check`` (``what`` names the
    file's content in its help) and ``--out``."""
    from brake_env.reproduce import FIT_RTOL, rtol_text

    ap = argparse.ArgumentParser(prog=prog, description=doc)
    ap.add_argument(
        "--check",
        action="store_true",
        help=f"exit 1 unless the shipped {what} is reproduced (every number to a relative tolerance of "
        f"{rtol_text(FIT_RTOL)}, the rest exactly; each differing field is printed)",
    )
    ap.add_argument("--out", type=Path, default=None, help="where to write (default: the shipped file)")
    return ap


def write_figures(out: Path, figures: dict[str, bytes]) -> None:
    """Each rendered figure (file name -> PNG bytes) into ``out``, atomically."""
    for name, png in figures.items():
        with atomic_open(out / name, "wb") as f:
            f.write(png)


def write_or_check_fit(doc: dict, path: Path, check: bool, what: str, done: str, rtol: float | None = None) -> int:
    """The end of a calibration script: with ``check``, exit status 0 only if ``path`` holds ``doc``
    (as JSON values: a fresh fit reproduces the shipped file; every number to the relative tolerance
    ``rtol``, default :data:`brake_env.reproduce.FIT_RTOL`, the rest exactly, see
    :func:`brake_env.reproduce.compare`; each differing field is printed); else write ``doc`` there
    atomically and print ``done``. ``what`` names the file's content in the messages."""
    import json

    from brake_env.files import atomic_write_text, read_json_file
    from brake_env.reproduce import FIT_RTOL
    from brake_env.reproduce import check as check_doc

    text = json.dumps(doc, indent=2, sort_keys=True) + "\n"
    if check:
        if not path.is_file():
            print(f"{path} does not exist: nothing to compare a fresh fit with")
            return 1
        try:
            shipped = read_json_file(path, what)
        except ValueError as exc:
            print(exc)
            return 1
        return check_doc(shipped, json.loads(text), FIT_RTOL if rtol is None else rtol, what, str(path))
    atomic_write_text(path, text)
    print(f"{path}: {done}")
    return 0
