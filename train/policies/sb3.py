"""SB3 / sb3-contrib / SBX models as policies: the loader (metadata, normalization, RL Zoo and
huggingface_sb3 folders), the actor extraction and its batched, deterministic prediction."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from brake_env import ENV_IDS

from ..algos import RECURRENT_ALGOS, SB3_ALGOS, SBX_ALGOS, algo_class, canonical_algo, is_sbx_model
from ..envs import ACTION_MODES, DEFAULT_ENV, _plant_options, check_history, make_env
from .base import Policy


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
