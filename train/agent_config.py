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

The algorithm is the file name's prefix (``ppo_direct.yml`` -> PPO), the action mode follows from
``env_wrapper`` (none: direct), the env version from the env id.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from brake_env import ENV_IDS

from .common import SB3_ALGOS

WRAPPER_MODES = {
    "baselines.wrappers.SlipReferenceWrapper": "slip",
    "baselines.wrappers.ResidualPIDWrapper": "residual",
    "baselines.SlipReferenceWrapper": "slip",
    "baselines.ResidualPIDWrapper": "residual",
}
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
    algo = path.stem.split("_", 1)[0].upper()
    if algo not in SB3_ALGOS:
        raise ValueError(
            f"{path}: the file name must start with the algorithm ({', '.join(SB3_ALGOS)}), e.g. ppo_direct.yml"
        )
    wrapper = hp.get("env_wrapper")
    if wrapper is not None and wrapper not in WRAPPER_MODES:
        raise ValueError(f"{path}: env_wrapper {wrapper!r} is not one of {sorted(set(WRAPPER_MODES))}")
    if hp.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"{path}: only policy 'MlpPolicy' is supported, got {hp.get('policy')!r}")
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
        action_mode=WRAPPER_MODES.get(wrapper, "direct"),
        n_envs=n_envs,
        timesteps=timesteps,
        normalize=normalize,
        history=env_kwargs.get("history"),
        hyperparams={k: v for k, v in hp.items() if k not in KIT_KEYS},
        path=str(path),
    )
