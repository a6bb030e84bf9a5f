"""Agent configurations: RL Zoo-format YAML files (``train/configs/*.yml``) read by ``brake train
--config``, ``brake benchmark --agent`` and ``python -m rl_zoo3.train --conf-file``.

One file holds one env id's hyperparameters, as RL Zoo writes them::

    brake_env/AircraftBrake-v1:
      n_envs: 64
      n_timesteps: !!float 6e6
      policy: 'MlpPolicy'
      normalize: true
      env_wrapper: baselines.wrappers.SlipReferenceWrapper   # optional: slip / residual mode
      n_steps: 64          # ... every other key goes to the SB3 algorithm's constructor
      batch_size: 1024

The algorithm is the file name's prefix in RL Zoo's spelling (``ppo_direct.yml`` -> PPO,
``ppo_lstm_direct.yml`` -> sb3-contrib's RecurrentPPO, ``sac_...`` -> SAC, ``sbx_sac_...`` -> SBX's
SAC in JAX, ``sbx_tqc``, ``sbx_crossq``, ``sbx_ppo`` likewise), the env version from
the env id. ``env_wrapper`` is one wrapper or RL Zoo's list of wrappers (each a name or
``{name: {kwargs}}``), in this order, each optional:

- ``brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}``: train on brakes of every
  age (``brake train --brake-age``);
- ``baselines.wrappers.SlipReferenceWrapper`` or ``baselines.wrappers.ResidualPIDWrapper``: the
  action mode (none: direct);
- ``monitor.wrappers.HUMSWrapper: {health_obs: true}``: the health-aware observation
  (``brake train --health-obs``).

``env_kwargs`` may set the env arguments of :data:`CONFIG_ENV_KWARGS`: ``history``, ``wear_pricing``,
``current_rise_rate`` (A/s, the servo current's apply-rate limit, which the evaluation applies too),
``lock_penalty_per_speed`` (a training reward option, as ``wear_pricing``), ``lock_min_speed`` and
``lock_slip`` (the lock criterion of the training envs only, :data:`train.envs.TRAINING_LOCK_OPTIONS`).

Values are checked when the file is read (a one-line ``ValueError`` naming the key): counts
(``n_envs``, ``n_timesteps``, ``n_steps``, ``batch_size``, ``n_epochs``, ``buffer_size``, ...) are
integers (an integral float such as ``!!float 6e6`` is accepted; a bool, a fraction, NaN or inf is
not) within :data:`COUNT_LIMITS` (``n_envs`` at most :data:`MAX_N_ENVS` = 4096, ``n_timesteps`` at
most 1e12); ``learning_rate``, ``clip_range`` and ``clip_range_vf`` are positive finite numbers or
RL Zoo's linear schedule ``lin_<float>`` (``lin_3e-4``: from 3e-4 at the start to 0 at the end,
``value * progress_remaining``, as RL Zoo's ``linear_schedule``), which the file keeps as written and
:func:`schedules` turns into the callable the algorithm takes.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from brake_env import ENV_IDS
from brake_env.params import WEAR_PRICINGS, check_sim_option

from .algos import SB3_ALGOS, SBX_ALGOS, policy_name
from .envs import SIM_OPTIONS, check_history

CONFIG_ENV_KWARGS = ("history", "wear_pricing", *SIM_OPTIONS)
"""The env arguments a configuration's ``env_kwargs`` may set."""

WRAPPER_MODES = {
    "baselines.wrappers.SlipReferenceWrapper": "slip",
    "baselines.wrappers.ResidualPIDWrapper": "residual",
    "baselines.SlipReferenceWrapper": "slip",
    "baselines.ResidualPIDWrapper": "residual",
}
AGE_WRAPPERS = ("brake_env.wrappers.RandomBrakeAge",)
HUMS_WRAPPERS = ("monitor.wrappers.HUMSWrapper", "monitor.HUMSWrapper")
ALGO_PREFIXES = {
    "ppo_lstm": "RECURRENTPPO",
    "recurrentppo": "RECURRENTPPO",
    **{name.lower().replace("-", "_"): name for name in SBX_ALGOS},
}
"""File-name prefixes that are not the algorithm's own name (RL Zoo calls RecurrentPPO ppo_lstm;
SBX's algorithms: ``sbx_sac_direct.yml`` -> SBX-SAC)."""
KIT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "env_kwargs")
"""RL Zoo keys that the kit maps onto brake-train settings (the rest go to the algorithm)."""
MAX_N_ENVS = 4096
"""The most parallel training envs a configuration may ask for (each is a full env: memory grows with it)."""
COUNT_LIMITS: dict[str, tuple[int, int]] = {
    "n_envs": (1, MAX_N_ENVS),
    "n_timesteps": (1, 10**12),
    "n_steps": (1, 10**6),
    "batch_size": (1, 10**7),
    "n_epochs": (1, 10**4),
    "buffer_size": (1, 10**8),
    "learning_starts": (0, 10**12),
    "train_freq": (1, 10**9),
    "target_update_interval": (1, 10**9),
}
"""Integer keys and their (lowest, highest) values: a count outside would fail deep inside the
algorithm (``n_steps: 0``) or exhaust memory (``n_envs: 100000000``)."""
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
"""Keys that take a positive number or RL Zoo's linear schedule ``lin_<float>``."""
FLOAT_KEYS: dict[str, tuple[float, float]] = {
    "gamma": (0.0, 1.0),
    "gae_lambda": (0.0, 1.0),
    "vf_coef": (0.0, math.inf),
    "max_grad_norm": (0.0, math.inf),
    "tau": (0.0, 1.0),
}
"""Float keys and their closed ranges (finite values only)."""


class LinearSchedule:
    """RL Zoo's linear schedule (``lin_<value>``): ``value * progress_remaining``, from ``value`` at the
    start of training to 0 at its end (picklable: SB3 saves the schedule with the model)."""

    def __init__(self, initial_value: float):
        self.initial_value = float(initial_value)

    def __call__(self, progress_remaining: float) -> float:
        return progress_remaining * self.initial_value

    def __repr__(self) -> str:
        return f"lin_{self.initial_value!r}"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, LinearSchedule) and other.initial_value == self.initial_value

    def __hash__(self) -> int:
        return hash(("lin", self.initial_value))


@dataclass(frozen=True)
class AgentConfig:
    """A learned agent's training configuration (see the module docstring)."""

    name: str
    algo: str
    env: str
    action_mode: str
    n_envs: int
    timesteps: int
    normalize: bool
    history: int | None = None
    wear_pricing: str | None = None
    current_rise_rate: float | None = None
    lock_penalty_per_speed: float | None = None
    lock_min_speed: float | None = None
    lock_slip: float | None = None
    health_obs: bool = False
    brake_age: dict[str, Any] | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    path: str | None = None


def builtin_configs() -> dict[str, Path]:
    """The shipped configurations by name (``ppo_direct``, ...)."""
    folder = Path(str(resources.files("train").joinpath("configs")))
    return {p.stem: p for p in sorted(folder.glob("*.yml"))}


def load_config(spec: str | Path) -> AgentConfig:
    """A shipped configuration by name, or a YAML file in RL Zoo format; ``ValueError`` if invalid."""
    import yaml

    path = builtin_configs().get(str(spec), Path(spec))
    if not path.is_file():
        raise ValueError(
            f"unknown agent configuration {spec!r}: give one of {sorted(builtin_configs())} or a .yml file"
        )
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: not a readable YAML file ({type(exc).__name__}: {exc})") from None
    if not isinstance(doc, dict) or len(doc) != 1:
        raise ValueError(f"{path}: expected one env id mapping to its hyperparameters (RL Zoo format)")
    env_id, hp = next(iter(doc.items()))
    versions = {v: k for k, v in ENV_IDS.items()}
    if env_id not in versions:
        raise ValueError(f"{path}: env id {env_id!r} is not one of {sorted(versions)}")
    if not isinstance(hp, dict):
        raise ValueError(f"{path}: the hyperparameters of {env_id} must be a mapping")
    algo = _algo_of(path)
    mode, brake_age, health_obs = _wrappers(path, hp.get("env_wrapper"))
    if hp.get("policy", policy_name(algo)) != policy_name(algo):
        raise ValueError(f"{path}: {algo} uses policy {policy_name(algo)!r}, got {hp.get('policy')!r}")
    if "policy_kwargs" in hp:
        hp = {**hp, "policy_kwargs": parse_policy_kwargs(path, hp["policy_kwargs"])}
    env_kwargs = hp.get("env_kwargs") or {}
    if not isinstance(env_kwargs, dict) or set(env_kwargs) - set(CONFIG_ENV_KWARGS):
        raise ValueError(f"{path}: env_kwargs may only set {', '.join(CONFIG_ENV_KWARGS)}, got {env_kwargs!r}")
    pricing = env_kwargs.get("wear_pricing")
    if pricing is not None and pricing not in WEAR_PRICINGS:
        raise ValueError(f"{path}: env_kwargs wear_pricing must be one of {WEAR_PRICINGS}, got {pricing!r}")
    env_kwargs = dict(env_kwargs)
    check_history(env_kwargs.get("history"), f"{path}: env_kwargs")
    for key in SIM_OPTIONS:
        value = env_kwargs.get(key)
        if isinstance(value, str):  # (YAML 1.1 reads 1e-2, without a dot, as a string)
            try:
                value = float(value)
            except ValueError:
                pass
        try:
            env_kwargs[key] = check_sim_option(key, value)
        except ValueError as exc:
            raise ValueError(f"{path}: env_kwargs {exc}") from None
    if "n_timesteps" not in hp:
        raise ValueError(f"{path}: n_timesteps (a number) is required")
    hp = check_hyperparams(path, hp)
    n_envs = hp.get("n_envs", 1)
    timesteps = hp["n_timesteps"]
    normalize = hp.get("normalize", False)
    if not isinstance(normalize, bool):
        raise ValueError(f"{path}: only normalize: true/false is supported, got {normalize!r}")
    return AgentConfig(
        name=path.stem,
        algo=algo,
        env=versions[env_id],
        action_mode=mode,
        n_envs=n_envs,
        timesteps=timesteps,
        normalize=normalize,
        history=env_kwargs.get("history"),
        wear_pricing=pricing,
        current_rise_rate=env_kwargs.get("current_rise_rate"),
        lock_penalty_per_speed=env_kwargs.get("lock_penalty_per_speed"),
        lock_min_speed=env_kwargs.get("lock_min_speed"),
        lock_slip=env_kwargs.get("lock_slip"),
        health_obs=health_obs,
        brake_age=brake_age,
        hyperparams={k: v for k, v in hp.items() if k not in KIT_KEYS},
        path=str(path),
    )


def _is_number(v: Any) -> bool:
    """A real number that is not a bool (Python or NumPy: a sweep's sample may be ``np.int64``)."""
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def check_count(key: str, value: Any, where: str = "") -> int:
    """A count of :data:`COUNT_LIMITS` as an ``int``; ``ValueError`` naming ``key`` for a bool, a
    non-integral or non-finite number, or a value outside its limits (a numeric string is read as
    the number it spells, as YAML reads ``6e6``)."""
    lo, hi = COUNT_LIMITS[key]
    prefix = f"{where}: " if where else ""
    err = f"{prefix}{key} must be an integer in [{lo}, {hi if hi < 10**6 else f'{hi:.0e}'}], got {value!r}"
    v = value
    if isinstance(v, str):
        try:
            v = float(v)
        except ValueError:
            raise ValueError(err) from None
    if not _is_number(v):
        raise ValueError(err)
    if isinstance(v, numbers.Integral):
        v = int(v)
    else:
        v = float(v)
        if not math.isfinite(v) or v != int(v):
            raise ValueError(err)
        v = int(v)
    if not lo <= v <= hi:
        raise ValueError(err)
    return v


def _schedule_value(key: str, value: Any, where: str = "") -> float | str | None:
    """A :data:`SCHEDULE_KEYS` value checked: a positive finite number or ``lin_<positive float>``."""
    prefix = f"{where}: " if where else ""
    err = ValueError(f"{prefix}{key} must be a positive number or RL Zoo's schedule 'lin_<float>', got {value!r}")
    if value is None and key == "clip_range_vf":
        return None
    if isinstance(value, str):
        kind, _, num = value.partition("_")
        try:
            v = float(num if kind == "lin" else value)
        except ValueError:
            raise err from None
        if not (math.isfinite(v) and v > 0):
            raise err
        return value if kind == "lin" else v
    if not _is_number(value) or not (math.isfinite(value) and value > 0):
        raise err
    return float(value)


def check_hyperparams(path: Path | str, hp: dict[str, Any]) -> dict[str, Any]:
    """``hp`` with its counts as ints and its schedules and floats checked (the module docstring);
    ``ValueError`` naming the key of the first bad value (and ``path``, where not empty)."""
    out = dict(hp)
    where = str(path)
    pre = f"{where}: " if where else ""
    for key, value in hp.items():
        if key in COUNT_LIMITS:
            if key == "train_freq" and isinstance(value, (list, tuple)):  # SB3's [n, "step" | "episode"]
                if len(value) != 2 or value[1] not in ("step", "episode"):
                    raise ValueError(f"{pre}train_freq must be an integer or [n, 'step' | 'episode'], got {value!r}")
                out[key] = [check_count(key, value[0], where), value[1]]
            else:
                out[key] = check_count(key, value, where)
        elif key in SCHEDULE_KEYS:
            out[key] = _schedule_value(key, value, where)
        elif key in FLOAT_KEYS:
            lo, hi = FLOAT_KEYS[key]
            v = value
            if isinstance(v, str):
                try:
                    v = float(v)
                except ValueError:
                    pass
            if not _is_number(v) or not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{pre}{key} must be a finite number in [{lo:g}, {hi:g}], got {value!r}")
            out[key] = float(v)
    if "gradient_steps" in hp:
        g = hp["gradient_steps"]
        if not isinstance(g, numbers.Integral) or isinstance(g, (bool, np.bool_)) or not (g == -1 or 1 <= g <= 10**6):
            raise ValueError(f"{pre}gradient_steps must be -1 or an integer in [1, 1e+06], got {g!r}")
        out["gradient_steps"] = int(g)
    return out


def schedules(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """The hyperparameters as the algorithm takes them: each ``lin_<float>`` of :data:`SCHEDULE_KEYS`
    becomes a :class:`LinearSchedule` (the configuration and the saved settings keep the string)."""
    out = dict(hyperparams)
    for key in SCHEDULE_KEYS:
        v = out.get(key)
        if isinstance(v, str):
            num = v.partition("_")[2]
            _schedule_value(key, v)
            out[key] = LinearSchedule(float(num))
    return out


def _algo_of(path: Path) -> str:
    stem = path.stem.lower()
    for prefix, algo in ALGO_PREFIXES.items():
        if stem.startswith(prefix + "_"):
            return algo
    algo = stem.split("_", 1)[0].upper()
    if algo not in SB3_ALGOS:
        names = {a.lower() for a in SB3_ALGOS if a not in ALGO_PREFIXES.values()} | set(ALGO_PREFIXES)
        raise ValueError(
            f"{path}: the file name must start with the algorithm (RL Zoo's name: {', '.join(sorted(names))}), "
            "e.g. ppo_direct.yml"
        )
    return algo


def _wrappers(path: Path, spec) -> tuple[str, dict[str, Any] | None, bool]:
    """(action mode, RandomBrakeAge arguments or None, health_obs) of an ``env_wrapper`` entry."""
    from brake_env.wrappers import RandomBrakeAge

    items = [] if spec is None else spec if isinstance(spec, list) else [spec]
    order = {**dict.fromkeys(AGE_WRAPPERS, 0), **dict.fromkeys(WRAPPER_MODES, 1), **dict.fromkeys(HUMS_WRAPPERS, 2)}
    mode, age, health, last = "direct", None, False, -1
    for item in items:
        if isinstance(item, dict) and len(item) == 1:
            name, kwargs = next(iter(item.items()))
            kwargs = kwargs or {}
        else:
            name, kwargs = item, {}
        if not isinstance(name, str) or name not in order or not isinstance(kwargs, dict):
            raise ValueError(f"{path}: env_wrapper {item!r} is not one of {sorted(order)} (optionally with kwargs)")
        rank = order[name]
        if rank <= last:
            raise ValueError(
                f"{path}: env_wrapper must list RandomBrakeAge, then the action-mode wrapper, then HUMSWrapper "
                "(each at most once)"
            )
        last = rank
        if rank == 0:
            if set(kwargs) - {"low", "high", "every"}:
                raise ValueError(f"{path}: RandomBrakeAge takes low, high, every; got {sorted(kwargs)}")
            age = {"low": 0.0, "high": 0.9, "every": 5, **kwargs}
            RandomBrakeAge.check_args(age["low"], age["high"], age["every"])
        elif rank == 1:
            if kwargs:
                raise ValueError(f"{path}: {name} takes no arguments here, got {kwargs!r}")
            mode = WRAPPER_MODES[name]
        else:
            if kwargs != {"health_obs": True}:
                raise ValueError(f"{path}: HUMSWrapper is used for the health observation: give {{health_obs: true}}")
            health = True
    return mode, age, health


def parse_policy_kwargs(path: Path | str, spec) -> dict[str, Any]:
    """``policy_kwargs`` as RL Zoo writes it (the string ``"dict(net_arch=[64], ...)"``, which RL Zoo
    evaluates) or a YAML mapping, read without ``eval``: only literal values are accepted."""
    import ast

    if isinstance(spec, dict):
        return dict(spec)
    err = ValueError(f"{path}: policy_kwargs must be a mapping or a string 'dict(key=literal, ...)', got {spec!r}")
    if not isinstance(spec, str):
        raise err
    try:
        node = ast.parse(spec.strip(), mode="eval").body
        if isinstance(node, ast.Dict):
            return dict(ast.literal_eval(node))
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict"):
            raise err
        if node.args or any(k.arg is None for k in node.keywords):
            raise err
        return {k.arg: ast.literal_eval(k.value) for k in node.keywords}
    except (SyntaxError, ValueError):
        raise err from None
