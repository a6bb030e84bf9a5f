"""Policies in one place: the :class:`Policy` every tool flies and every way to get one.

:func:`load_policy` takes a spec: a built-in controller (``pid``, ``pid-adaptive``, ``zero``,
``full``, ``random``), an SB3/sb3-contrib/SBX model ``.zip`` or its folder (the kit's, an RL Zoo run,
a huggingface_sb3 repository: :mod:`train.policies.sb3`), a TorchScript/ONNX file or a Python
``module:callable`` (:mod:`train.policies.external`); :func:`as_policy` wraps a Python callable or
object. Each checks what it loads and what the policy returns (one ``ValueError`` naming it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..envs import ACTION_MODES, DEFAULT_ENV, check_env_version
from .base import BUILTIN_POLICIES, Policy
from .external import _callable_policy, _file_policy, as_policy
from .sb3 import _load_sb3, _model_in_folder

__all__ = ["BUILTIN_POLICIES", "Policy", "as_policy", "load_policy"]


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
    (:mod:`train.policies.external`). The PID acts in the direct mode only. ``env`` is the env
    version (default: a model's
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
        if algo is not None:
            raise ValueError(f"--algo names an SB3 model's algorithm, not the {spec!r} policy's")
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
        if algo is not None:
            raise ValueError(f"--algo names an SB3 model's algorithm, not the policy {spec!r}'s")
        return _callable_policy(spec, action_mode, env)
    if path.suffix in external.FILE_SUFFIXES:
        if algo is not None:
            raise ValueError(f"--algo names an SB3 model's algorithm, not {spec!r}'s (a TorchScript/ONNX file)")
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
