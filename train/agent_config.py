"""Agent configurations: RL Zoo-format YAML files (``train/configs/*.yml``) read by ``brake-train
--config``, ``brake-benchmark --agent`` and ``python -m rl_zoo3.train --conf-file``.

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
``ppo_lstm_direct.yml`` -> sb3-contrib's RecurrentPPO, ``sac_...`` -> SAC), the env version from
the env id. ``env_wrapper`` is one wrapper or RL Zoo's list of wrappers (each a name or
``{name: {kwargs}}``), in this order, each optional:

- ``brake_env.wrappers.RandomBrakeAge: {low: 0.0, high: 0.9, every: 5}``: train on brakes of every
  age (``brake-train --brake-age``);
- ``baselines.wrappers.SlipReferenceWrapper`` or ``baselines.wrappers.ResidualPIDWrapper``: the
  action mode (none: direct);
- ``monitor.wrappers.HUMSWrapper: {health_obs: true}``: the health-aware observation
  (``brake-train --health-obs``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from brake_env import ENV_IDS

from .common import SB3_ALGOS, policy_name

WRAPPER_MODES = {
    "baselines.wrappers.SlipReferenceWrapper": "slip",
    "baselines.wrappers.ResidualPIDWrapper": "residual",
    "baselines.SlipReferenceWrapper": "slip",
    "baselines.ResidualPIDWrapper": "residual",
}
AGE_WRAPPERS = ("brake_env.wrappers.RandomBrakeAge",)
HUMS_WRAPPERS = ("monitor.wrappers.HUMSWrapper", "monitor.HUMSWrapper")
ALGO_PREFIXES = {"ppo_lstm": "RECURRENTPPO", "recurrentppo": "RECURRENTPPO"}
"""File-name prefixes that are not the algorithm's own name (RL Zoo calls RecurrentPPO ppo_lstm)."""
KIT_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_wrapper", "env_kwargs")
"""RL Zoo keys that the kit maps onto brake-train settings (the rest go to the algorithm)."""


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
    if not isinstance(env_kwargs, dict) or set(env_kwargs) - {"history"}:
        raise ValueError(f"{path}: env_kwargs may only set 'history', got {env_kwargs!r}")
    try:
        n_envs = int(hp.get("n_envs", 1))
        timesteps = int(float(hp["n_timesteps"]))
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"{path}: n_timesteps (a number) is required, n_envs must be an integer") from None
    if n_envs < 1 or timesteps < 1:
        raise ValueError(f"{path}: n_envs and n_timesteps must be >= 1")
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
        health_obs=health_obs,
        brake_age=brake_age,
        hyperparams={k: v for k, v in hp.items() if k not in KIT_KEYS},
        path=str(path),
    )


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
