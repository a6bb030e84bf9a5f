"""PyTorch's multi-tensor ("foreach") optimizer steps for the kit's SB3 models.

On the CPU, PyTorch's Adam (and RMSprop, SGD) step each parameter tensor in a Python loop unless
told otherwise (``foreach`` is chosen by default only for CUDA tensors). The multi-tensor
implementation performs the same element-wise operations on the same values in the same order,
grouped into one call per operation: with torch 2.13 on this CPU the parameters after any number
of updates are **bit for bit** those of the loop (``tests/test_optim.py`` trains PPO, SAC and
RecurrentPPO both ways and compares every parameter with ``torch.equal``), while a PPO update of
the kit's direct recipe takes about a quarter less time (``brake speed --only ppo``:
docs/speed.md). ``brake train`` switches every optimizer of a new or resumed SB3 model to it
(:func:`use_foreach`); the fused kernels (``fused=True``) round differently and are not used.
"""

from __future__ import annotations

from typing import Any


def optimizers(model: Any) -> list:
    """Every ``torch.optim.Optimizer`` an SB3 model steps: its policy's (PPO, A2C, RecurrentPPO),
    its actor's and critics' (SAC, TD3, TQC, DDPG), the entropy coefficient's (SAC, TQC)."""
    import torch

    found: list = []
    holders = [model, getattr(model, "policy", None)]
    pol = getattr(model, "policy", None)
    for name in ("actor", "critic", "qf", "critic_target"):
        holders.append(getattr(pol, name, None))
    for h in holders:
        if h is None:
            continue
        for v in vars(h).values():
            if isinstance(v, torch.optim.Optimizer) and all(v is not o for o in found):
                found.append(v)
    return found


def use_foreach(model: Any) -> int:
    """Switch every optimizer of an SB3 (PyTorch) model to the multi-tensor step (module
    docstring): the same updates, faster. Call it again after ``load``, which restores the saved
    parameter groups. Returns the number of optimizers switched (0 for an SBX model)."""
    n = 0
    for opt in optimizers(model):
        if "foreach" not in opt.defaults:  # (an optimizer without a multi-tensor implementation)
            continue
        for group in opt.param_groups:
            group["foreach"] = True
        opt.defaults["foreach"] = True
        n += 1
    return n
