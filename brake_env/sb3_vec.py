"""Deprecated alias of :mod:`train.sb3_vec` (the SB3 adapter left the physics package).

``from brake_env.sb3_vec import BrakeSB3VecEnv`` still works for this release, with a
``DeprecationWarning``; import from ``train.sb3_vec``. Nothing in ``brake_env`` imports this
module, so ``import brake_env`` and its other modules never import Stable-Baselines3.
"""

from __future__ import annotations

import warnings

warnings.warn(
    "brake_env.sb3_vec is deprecated and will be removed: import BrakeSB3VecEnv from train.sb3_vec",
    DeprecationWarning,
    stacklevel=2,
)

from train.sb3_vec import BrakeSB3VecEnv, make_sb3_vec_env  # noqa: E402

__all__ = ["BrakeSB3VecEnv", "make_sb3_vec_env"]
