"""The algorithm registry: the SB3, sb3-contrib and SBX algorithms the tools train and load, by the
kit's names."""

from __future__ import annotations

from typing import Any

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


def no_log_folder(model) -> None:
    """Give an SB3 model without a TensorBoard log a logger with no outputs: SB3's own default
    (``logger.configure(None)`` at every ``learn``) makes an empty ``/tmp/SB3-<date>`` folder each
    time. The values it records are the same; with a TensorBoard log SB3's logger is kept."""
    if getattr(model, "tensorboard_log", None) is None:
        from stable_baselines3.common.logger import Logger

        model.set_logger(Logger(folder=None, output_formats=[]))
