"""The envs the tools fly: their versions and action modes, the env factory, and the env options a
training run or a model's metadata may set (checked)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from brake_env import ENV_IDS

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
