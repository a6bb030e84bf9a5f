"""The multi-tensor optimizer steps (train/optim.py) give the same training, bit for bit."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.sb3


def _params(cls, foreach: bool, steps: int, **kw):
    import torch
    from stable_baselines3.common.vec_env import VecNormalize

    from train.optim import use_foreach
    from train.sb3_vec import BrakeSB3VecEnv

    torch.set_num_threads(1)
    venv = VecNormalize(BrakeSB3VecEnv(4, seed=0, version=1))
    model = cls("MlpPolicy", venv, seed=0, device="cpu", **kw)
    if foreach:
        assert use_foreach(model) == (3 if cls.__name__ == "SAC" else 1)  # SAC: actor, critic, entropy
    model.learn(steps)
    return torch.cat([p.detach().flatten() for p in model.policy.parameters()]), model


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_foreach_optimizers_train_bit_for_bit_as_the_loop(algo):
    import stable_baselines3 as sb3
    import torch

    kw = {"n_steps": 32, "batch_size": 64, "n_epochs": 3} if algo == "PPO" else {"learning_starts": 40}
    steps = 384 if algo == "PPO" else 120
    loop, _ = _params(getattr(sb3, algo), False, steps, **kw)
    fast, model = _params(getattr(sb3, algo), True, steps, **kw)
    assert not torch.equal(loop, _params(getattr(sb3, algo), False, steps // 2, **kw)[0])  # (the updates ran)
    assert torch.equal(loop, fast)
    from train.optim import optimizers

    assert all(g["foreach"] for o in optimizers(model) for g in o.param_groups)


def test_brake_train_steps_its_optimizers_with_foreach_and_a_load_can_switch_again(tmp_path):
    from stable_baselines3 import PPO

    from train.optim import optimizers, use_foreach
    from train.training import train

    out = tmp_path / "run"
    train("PPO", 256, 4, 0, out, "direct", None, progress=False, hyperparams={"n_steps": 64, "batch_size": 64})
    model = PPO.load(out / "model.zip", device="cpu")
    groups = [g for o in optimizers(model) for g in o.param_groups]
    assert groups and all(g["foreach"] for g in groups)  # (saved as trained)
    for g in groups:
        g["foreach"] = None
    assert use_foreach(model) == 1 and all(g["foreach"] for g in groups)
