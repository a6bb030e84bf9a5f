"""Weights & Biases tracking of ``brake train --wandb PROJECT``.

The run gets the training's TensorBoard log, synced as it is written (``wandb.tensorboard.patch``
on the run's TensorBoard folder, W&B's ``sync_tensorboard``): SB3's ``train/`` and ``rollout/``
scalars, the kit's per-landing means (``landing/stop_rate``, ``lock_rate``, ``stopping_distance_m``,
``brake_life_used_pct``, ... of :class:`train.callbacks.LandingMetricsCallback`), the periodic
validation evaluations (``val/``, never the test split). Its config holds the training settings
(algorithm, env, action mode, seed, hyperparameters, ...), the algorithm's effective hyperparameters and the kit's
version; its summary the final evaluation against the PID (``final/agent/...``,
``final/pid/...``) and the training's speed. A resumed training (``--resume --wandb``) continues
the same W&B run (its id is kept in the checkpoint's settings).

Nothing is uploaded unless ``--wandb`` is given, and then as W&B's own settings say:
``WANDB_MODE=offline`` (or ``--wandb-mode offline``) keeps the run on disk (``wandb sync`` uploads it
later), ``WANDB_DIR`` sets where (default: the training's ``--out`` folder).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

MODES = ("online", "offline", "disabled")

MODEL_HYPERPARAMS = (
    "learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda", "clip_range", "ent_coef",
    "vf_coef", "max_grad_norm", "target_kl", "buffer_size", "learning_starts", "tau", "train_freq",
    "gradient_steps", "policy_kwargs", "use_sde", "sde_sample_freq", "normalize_advantage",
)  # fmt: skip
"""The SB3 model attributes logged as ``algo_params`` in the run config (those it has)."""


def require_wandb():
    """The ``wandb`` module; ``ValueError`` with the install hint if it is missing."""
    try:
        import wandb
    except ImportError:
        raise ValueError(
            "--wandb needs the wandb package: pip install 'aircraft-brake-gym[train]' (or pip install wandb)"
        ) from None
    return wandb


@dataclass(frozen=True)
class WandbOptions:
    """Where a training's W&B run goes: ``project``, optional ``entity``, ``group``, ``tags``, ``name``
    and ``mode`` (``online``, ``offline``, ``disabled``; None: ``WANDB_MODE``, else online)."""

    project: str
    entity: str | None = None
    group: str | None = None
    tags: tuple[str, ...] = field(default_factory=tuple)
    name: str | None = None
    mode: str | None = None

    def __post_init__(self) -> None:
        if not str(self.project).strip():
            raise ValueError("--wandb: the project name is empty")
        if self.mode is not None and self.mode not in MODES:
            raise ValueError(f"--wandb-mode must be one of {MODES}, got {self.mode!r}")


def _plain(v: Any) -> Any:
    """``v`` as JSON-friendly config: numbers, strings, lists and dicts kept, anything else as text."""
    from brake_env.files import jsonable

    v = jsonable(v)
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return str(v)


def model_hyperparams(model) -> dict[str, Any]:
    """The effective hyperparameters of an SB3 ``model`` (:data:`MODEL_HYPERPARAMS` it has)."""
    return {k: _plain(getattr(model, k)) for k in MODEL_HYPERPARAMS if hasattr(model, k)}


def tensorboard_run_dir(tensorboard: str | os.PathLike, tb_log_name: str) -> Path:
    """The folder SB3's ``learn(tb_log_name=..., reset_num_timesteps=False)`` logs into (its rule)."""
    from stable_baselines3.common.utils import get_latest_run_id

    return Path(tensorboard) / f"{tb_log_name}_{get_latest_run_id(str(tensorboard), tb_log_name)}"


class WandbRun:
    """The W&B run of one training: :meth:`start` when training starts, :meth:`summary` any time
    after, :meth:`finish` at the end (:func:`session` does that)."""

    def __init__(self, options: WandbOptions):
        self.options = options
        self.wandb = require_wandb()
        self.run = None

    def start(self, config: dict[str, Any], tb_run_dir: str | os.PathLike, out: Path, run_id: str | None = None) -> str:
        """Open the run (``run_id``: resume that one) syncing the TensorBoard folder ``tb_run_dir``;
        returns the run's id."""
        wandb, o = self.wandb, self.options
        if wandb.patched["tensorboard"]:
            wandb.tensorboard.unpatch()  # (an earlier training of this process that did not finish)
        # the root is the run's own folder, so the scalars keep their names (landing/stop_rate);
        # with a root given, W&B does not wait 10 s at the end to guess it
        wandb.tensorboard.patch(root_logdir=str(tb_run_dir))
        try:
            run = wandb.init(
                project=o.project,
                entity=o.entity,
                group=o.group,
                tags=list(o.tags) or None,
                name=o.name,
                mode=o.mode,
                dir=None if os.environ.get("WANDB_DIR") else str(out),
                config=_plain(config),
                id=run_id,
                resume="allow" if run_id else None,
            )
        except Exception as exc:  # (not logged in, no network, a bad WANDB_* setting: one line)
            wandb.tensorboard.unpatch()
            msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise ValueError(
                f"--wandb: W&B could not start the run: {type(exc).__name__}: {msg} "
                "(WANDB_MODE=offline keeps it on disk without an account)"
            ) from None
        self.run = run
        return run.id

    def summary(self, values: dict[str, Any], prefix: str = "") -> None:
        """Put ``values`` (nested dicts flattened to ``a/b`` keys) into the run's summary."""
        if self.run is None:
            return
        flat: dict[str, Any] = {}

        def walk(d: dict, pre: str) -> None:
            for k, v in d.items():
                if isinstance(v, dict):
                    walk(v, f"{pre}{k}/")
                else:
                    flat[f"{pre}{k}"] = _plain(v)

        walk(values, prefix)
        self.run.summary.update(flat)

    def finish(self, exit_code: int = 0) -> None:
        """Close the run (the TensorBoard sync flushed) and undo the TensorBoard patch."""
        if self.run is not None:
            self.run.finish(exit_code=exit_code)
            self.run = None
        if self.wandb.patched["tensorboard"]:
            self.wandb.tensorboard.unpatch()


@contextlib.contextmanager
def session(options: WandbOptions | None) -> Iterator[WandbRun | None]:
    """A command's :class:`WandbRun` for ``options`` (None: no tracking), finished when the block ends
    (exit code 1 if it raised), then W&B's service shut down (``wandb.teardown``): ``finish()``
    returns before the service has written the run's last records, a command is done only when its
    run directory is complete."""
    if options is None:
        yield None
        return
    tracker = WandbRun(options)
    try:
        yield tracker
    except BaseException:
        tracker.finish(exit_code=1)
        tracker.wandb.teardown(1)
        raise
    tracker.finish(0)
    tracker.wandb.teardown(0)
