"""Policies from outside the kit: a Python callable (``module:attr``), a TorchScript or an ONNX file.

All follow one batch contract: observations ``float32 [n, obs_dim]`` in, actions ``[n, 1]`` (or
``[n]``) out, finite. :func:`train.policies.load_policy` turns them into a :class:`train.policies.Policy`.

A ``module:attr`` spec names an importable module (``pkg.mod:policy``; a module of the current
folder is found as ``python -m`` finds it) or a Python file (``path/to/file.py:policy``) and an
attribute of it, resolved by one rule:

* a class is instantiated with no arguments; a function with no parameters is a factory and is
  called; what either returns (or the attribute itself otherwise) is the policy;
* the policy is an object with a ``predict(obs)`` method (used; a returned tuple gives its first
  item, as SB3's ``(actions, state)``) or a callable ``f(obs)``;
* an optional ``reset`` hook: ``reset()`` (no parameter) is called at the start of every landing,
  and the policy then runs one landing at a time; ``reset(mask)`` (one parameter) is called with
  the bool array of the lanes whose landing starts now, and the policy runs all lanes in one batch;
  no hook: a stateless policy, run in one batch;
* optional attributes ``action_mode`` (``"direct"`` default, ``"slip"``, ``"residual"``) and
  ``env`` (``"v1"`` default), on the policy or its module.

A TorchScript (``.pt``, ``.ts``) or ONNX (``.onnx``) file maps the observation batch to actions;
its action mode, env version and observation settings come from ``<file>.json`` beside it (as
:func:`train.export.export_policy` writes it), else from the arguments (default direct, v1).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from ..envs import ACTION_MODES, DEFAULT_ENV, ENV_VERSIONS
from .base import Policy
from .sb3 import _meta_env_kwargs

FILE_SUFFIXES = (".pt", ".ts", ".onnx")
"""The policy files :func:`train.policies.load_policy` loads besides SB3 ``.zip`` models."""


def is_callable_spec(spec: str) -> bool:
    """Whether ``spec`` reads ``module:attr`` (or ``file.py:attr``)."""
    mod, sep, attr = str(spec).rpartition(":")
    return bool(sep and mod and attr) and all(p.isidentifier() for p in attr.split("."))


def _import(spec: str, mod: str):
    if mod.endswith(".py"):
        path = Path(mod)
        if not path.is_file():
            raise ValueError(f"policy {spec!r}: no file {mod}")
        name = f"_brake_policy_{abs(hash(str(path.resolve())))}"
        try:
            s = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(s)  # type: ignore[arg-type]
            sys.modules[name] = module
            s.loader.exec_module(module)  # type: ignore[union-attr]
        except Exception as exc:
            sys.modules.pop(name, None)
            raise ValueError(f"policy {spec!r}: cannot import {mod}: {type(exc).__name__}: {exc}") from None
        return module
    try:
        try:
            return importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            # a console script (``brake``) has no current folder on sys.path, ``python -m`` has: a module of
            # the folder the command runs in (examples.callable_policy from the repository) is found as there
            cwd = os.getcwd()
            if exc.name != mod.partition(".")[0] or cwd in sys.path or "" in sys.path:
                raise
            sys.path.append(cwd)
            return importlib.import_module(mod)
    except Exception as exc:
        raise ValueError(f"policy {spec!r}: cannot import {mod}: {type(exc).__name__}: {exc}") from None


def _n_required(fn) -> int | None:
    """The number of parameters ``fn`` needs (None if its signature cannot be read)."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return None
    kinds = (inspect.Parameter.POSITIONAL_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    if any(p.kind == inspect.Parameter.VAR_POSITIONAL for p in sig.parameters.values()):
        return None
    return sum(p.kind in kinds and p.default is inspect.Parameter.empty for p in sig.parameters.values())


def resolve(spec: str) -> tuple[Any, Any]:
    """(policy object, module) of a ``module:attr`` spec (see the module's rule)."""
    mod, _, attr = str(spec).rpartition(":")
    module = _import(spec, mod)
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"policy {spec!r}: {mod} has no attribute {attr!r}")
        obj = getattr(obj, part)
    try:
        if inspect.isclass(obj):
            obj = obj()
        elif inspect.isfunction(obj) and not inspect.signature(obj).parameters:
            obj = obj()
    except Exception as exc:
        raise ValueError(f"policy {spec!r}: building the policy failed: {type(exc).__name__}: {exc}") from None
    if not (callable(getattr(obj, "predict", None)) or callable(obj)):
        raise ValueError(f"policy {spec!r}: {attr} is neither callable nor has a predict(obs) method")
    return obj, module


def checked_batch(name: str, fn: Callable[[np.ndarray], Any]) -> Callable[[np.ndarray], np.ndarray]:
    """``fn`` on a float32 ``[n, obs_dim]`` batch, its output checked: ``[n, 1]`` float32, finite."""

    def call(obs: np.ndarray) -> np.ndarray:
        x = np.ascontiguousarray(obs, dtype=np.float32)
        if x.ndim == 1:
            x = x[None]
        n = x.shape[0]
        try:
            out = fn(x)
        except Exception as exc:
            raise ValueError(f"policy {name!r}: failed on a batch of {n}: {type(exc).__name__}: {exc}") from None
        if isinstance(out, tuple) and out:
            out = out[0]
        try:
            raw = np.asarray(out)
        except Exception:  # (TypeError, ValueError; a torch tensor that requires grad: RuntimeError)
            raise ValueError(f"policy {name!r}: returned {type(out).__name__}, not an array of actions") from None
        if raw.dtype.kind not in "iuf":  # (complex: its imaginary part would be dropped; str: parsed; bool, object)
            raise ValueError(
                f"policy {name!r}: returned {type(out).__name__} of dtype {raw.dtype}, not an array of actions: "
                "want real numbers"
            )
        with np.errstate(over="ignore"):
            a = raw.astype(np.float32, copy=False)
        if raw.dtype.kind == "f" and not np.isfinite(a).all() and np.isfinite(raw).all():
            a = np.clip(raw, -1e30, 1e30).astype(np.float32)  # (finite beyond float32: the env clips it to [-1, 1])
        if a.shape == (n,):
            a = a.reshape(n, 1)
        if a.shape != (n, 1):
            raise ValueError(
                f"policy {name!r}: returned actions of shape {a.shape} for {n} observations; want ({n}, 1)"
            )
        if not np.isfinite(a).all():
            raise ValueError(f"policy {name!r}: returned non-finite actions")
        return a

    return call


def option(
    spec: str, obj: Any, module: Any, key: str, given: str | None, allowed: tuple[str, ...], default: str
) -> str:
    """A policy's ``action_mode``/``env``: its attribute (or its module's), the argument, else the default."""
    own = getattr(obj, key, getattr(module, key, None))
    if own is not None:
        if own not in allowed:
            raise ValueError(f"policy {spec!r}: {key} {own!r} is not one of {allowed}")
        if given is not None and given != own:
            raise ValueError(f"policy {spec!r}: {key} {given!r} given, but the policy declares {own!r}")
        return own
    return given or default


def hooks(spec: str, obj: Any) -> tuple[Callable[[np.ndarray], Any], Callable | None, bool]:
    """(batch function, reset hook, whether the hook takes the lanes' mask)."""
    fn = obj.predict if callable(getattr(obj, "predict", None)) else obj
    reset = getattr(obj, "reset", None)
    if reset is None:
        return fn, None, False
    if not callable(reset):
        raise ValueError(f"policy {spec!r}: its reset attribute is not callable")
    n = _n_required(reset)
    if n not in (0, 1):
        raise ValueError(f"policy {spec!r}: reset must take no argument or one (the mask of lanes that start)")
    return fn, checked_reset(spec, reset), n == 1


def checked_reset(name: str, reset: Callable) -> Callable:
    """``reset`` whose failure is a ``ValueError`` naming the policy (what every tool reports in one
    line, as it does a bad action)."""

    def call(*args):
        try:
            return reset(*args)
        except Exception as exc:
            raise ValueError(f"policy {name!r}: its reset hook failed: {type(exc).__name__}: {exc}") from None

    return call


def file_function(path: Path) -> Callable[[np.ndarray], np.ndarray]:
    """The batch function of a TorchScript (``.pt``/``.ts``) or ONNX (``.onnx``) policy file."""
    if not path.is_file():
        raise ValueError(f"policy {str(path)!r}: no such file")
    if path.suffix == ".onnx":
        try:
            import onnxruntime as ort
        except ImportError:
            raise ValueError(
                f"policy {str(path)!r}: ONNX policies need onnxruntime (pip install 'aircraft-brake-gym[onnx]')"
            ) from None
        try:
            sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        except Exception as exc:
            raise ValueError(f"policy {str(path)!r}: cannot load as ONNX: {type(exc).__name__}: {exc}") from None
        inp = sess.get_inputs()[0].name

        def run_onnx(x: np.ndarray) -> np.ndarray:
            return sess.run(None, {inp: x})[0]

        return run_onnx
    import torch as th

    try:
        with warnings.catch_warnings():  # torch.jit is deprecated for new code, still the file format
            warnings.simplefilter("ignore", DeprecationWarning)
            mod = th.jit.load(str(path), map_location="cpu")
    except Exception as exc:
        raise ValueError(f"policy {str(path)!r}: cannot load as TorchScript: {type(exc).__name__}: {exc}") from None
    mod.eval()

    def run_ts(x: np.ndarray) -> np.ndarray:
        before = th.get_num_threads()  # one thread, as the SB3 models run (train.policies.sb3.sb3_actor)
        th.set_num_threads(1)
        try:
            with th.no_grad():
                return mod(th.from_numpy(x)).float().numpy()
        finally:
            th.set_num_threads(before)

    return run_ts


def _batch_policy(
    name: str,
    fn: Callable[[np.ndarray], Any],
    action_mode: str,
    env: str,
    reset: Callable | None = None,
    masked: bool = False,
    env_kwargs: dict | None = None,
) -> Policy:
    """A Policy of a batch function (:mod:`train.policies.external`'s contract): ``act`` on one observation,
    ``act_batch`` on K lanes unless ``reset`` takes no mask (then one landing at a time)."""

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
    """A Python callable or object (:mod:`train.policies.external`'s rule, without the import) as a Policy;
    a :class:`Policy` is returned as it is."""

    if isinstance(obj, Policy):
        return obj
    label = name or getattr(obj, "__name__", type(obj).__name__)
    if not (callable(getattr(obj, "predict", None)) or callable(obj)):
        raise ValueError(f"policy {label!r}: neither callable nor has a predict(obs) method")
    mode = option(label, obj, None, "action_mode", action_mode, ACTION_MODES, "direct")
    e = option(label, obj, None, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    fn, reset, masked = hooks(label, obj)
    return _batch_policy(label, fn, mode, e, reset, masked)


def _callable_policy(spec: str, action_mode: str | None, env: str | None) -> Policy:
    """A ``module:attr`` policy (see :mod:`train.policies.external` for the rule)."""

    obj, module = resolve(spec)
    mode = option(spec, obj, module, "action_mode", action_mode, ACTION_MODES, "direct")
    e = option(spec, obj, module, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    fn, reset, masked = hooks(spec, obj)
    return _batch_policy(spec, fn, mode, e, reset, masked)


def _file_policy(path: Path, action_mode: str | None, env: str | None) -> Policy:
    """A TorchScript or ONNX policy file, its settings from ``<file>.json`` beside it if there is one."""
    from brake_env.files import read_json_file

    fn = file_function(path)
    side = path.with_name(path.name + ".json")
    meta = read_json_file(side, "policy metadata") if side.is_file() else {}
    if not isinstance(meta, dict):
        raise ValueError(f"policy metadata {side} is not a JSON object")
    env_kwargs = _meta_env_kwargs(meta, f"{side}:")
    declared = SimpleNamespace(**{k: meta[k] for k in ("action_mode", "env") if k in meta})
    mode = option(str(path), declared, None, "action_mode", action_mode, ACTION_MODES, "direct")
    e = option(str(path), declared, None, "env", env, ENV_VERSIONS, DEFAULT_ENV)
    return _batch_policy(str(path), fn, mode, e, env_kwargs=env_kwargs)
