"""Export the deterministic actor of an SB3 model to TorchScript or ONNX (:func:`export_policy`).

The exported file maps raw observations ``float32 [n, obs_dim]`` to the actions the SB3 model
predicts deterministically: the VecNormalize observation normalization (in float64, as SB3
computes it), the actor network and the clip to the action space are all inside it. Beside it,
``<file>.json`` records the action mode, env version and observation settings, so that
``brake eval --policy FILE`` runs it in the same env as the model.

TorchScript runs PyTorch's own operations: the SB3 model's records, bit for bit. ONNX cannot:
PyTorch's CPU ``tanh`` is MKL's ``vsTanh``, whose last bit depends on the CPU (the SB3 model's own
records change under ``MKL_CBWR=AVX2``), and with one observation row PyTorch's matrix product
takes another summation order; the exported tanh is the correctly rounded one (float64, then
float32; :func:`_onnx_tanh`), within 1 ulp of PyTorch's, so the actions are within 1e-6 (56 %
of them equal; the same at every ONNX Runtime graph optimization level). The
closed loop amplifies those last bits: measured on ``ppo_direct`` (32 test scenarios x wear 0 and
0.9), no record is bit-identical, every stop/lock outcome is the same, the mean stopping distance
differs by 0.17 %, per landing by < 1 % on most and by 17 % on the worst; the SB3 model against itself under
``MKL_CBWR=AVX2`` differs more (1.5 % mean distance, one landing locks). The tolerance the tests
hold an exported ONNX policy's records to on three scenarios (tests/test_any_policy.py
``ONNX_RECORD_RTOL``): the same stop and lock flags; distance and brake life used within 2 %,
tire life used and return within 5 %.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from brake_env.files import atomic_write_bytes, write_json


def _parts(model_zip: str | Path, vecnormalize: str | Path | None):
    """(policy, layers, (mean, std, clip) or None, (low, high))."""
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from .algos import is_sbx_model
    from .policies import load_policy
    from .policies.sb3 import _gaussian_mean, _plain_layers

    pol = load_policy(str(model_zip), vecnormalize=vecnormalize)
    if is_sbx_model(pol.model):
        raise ValueError(
            f"{model_zip}: an SBX (JAX) model cannot be exported; only SB3's PyTorch MLP actor-critic (PPO, A2C) can"
        )
    sb3 = getattr(pol.model, "policy", None)
    layers = _plain_layers(sb3) if sb3 is not None and _gaussian_mean(pol.model) is not None else None
    if layers is None:
        raise ValueError(
            f"{model_zip}: only an MLP actor-critic with a Gaussian action (PPO, A2C; not recurrent) can be exported"
        )
    norm = None
    if pol.normalization_file is not None:
        vn = VecNormalize.load(str(pol.normalization_file), DummyVecEnv([pol.make_env]))
        if vn.norm_obs:
            rms = vn.obs_rms
            norm = (np.asarray(rms.mean, np.float64), np.sqrt(rms.var + vn.epsilon), float(vn.clip_obs))
    space = sb3.action_space
    return pol, layers, norm, (space.low.astype(np.float32), space.high.astype(np.float32))


def _torch_module(layers, norm, bounds):
    import torch as th

    mods: list[Any] = []
    for f, args in layers:
        if f is th.nn.functional.linear:
            lin = th.nn.Linear(args[0].shape[1], args[0].shape[0])
            with th.no_grad():
                lin.weight.copy_(args[0])
                lin.bias.copy_(args[1])
            mods.append(lin)
        else:
            mods.append(th.nn.Tanh() if f is th.tanh else th.nn.ReLU())

    class Actor(th.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = th.nn.Sequential(*mods)
            d = layers[0][1][0].shape[1]
            mean, std, clip = norm if norm is not None else (np.zeros(d), np.ones(d), float("inf"))
            self.normalize = norm is not None
            self.register_buffer("mean", th.tensor(mean, dtype=th.float64))
            self.register_buffer("std", th.tensor(std, dtype=th.float64))
            self.clip = float(clip) if norm is not None else 0.0
            self.register_buffer("low", th.tensor(bounds[0]))
            self.register_buffer("high", th.tensor(bounds[1]))

        def forward(self, obs: th.Tensor) -> th.Tensor:
            x = obs
            if self.normalize:
                x = th.clamp((obs.double() - self.mean) / self.std, -self.clip, self.clip).float()
            a = self.net(x.float())
            return th.maximum(th.minimum(a, self.high), self.low)

    return Actor().eval()


def _onnx_tanh(x: str, out: str) -> list:
    """ONNX nodes of ``out = tanh(x)`` on float32: in float64, rounded once to float32.

    ONNX Runtime's float32 ``Tanh`` (MLAS's rational approximation) is up to 104 ulp from the
    exact value; the float64 one rounded to float32 is the correctly rounded tanh. PyTorch's CPU
    ``tanh`` (MKL's VML ``vsTanh``, 1 ulp, its result depending on the CPU's instruction set:
    ``MKL_CBWR=AVX2`` changes it on an AVX-512 machine) is within 1 ulp of it everywhere and equal
    on most inputs (tests/test_any_policy.py). No ONNX graph computes MKL's function bit for bit."""
    from onnx import TensorProto, helper

    return [
        helper.make_node("Cast", [x], [f"{out}_x64"], to=TensorProto.DOUBLE),
        helper.make_node("Tanh", [f"{out}_x64"], [f"{out}_y64"]),
        helper.make_node("Cast", [f"{out}_y64"], [out], to=TensorProto.FLOAT),
    ]


def _onnx_model(layers, norm, bounds):
    import onnx
    import torch as th
    from onnx import TensorProto, helper, numpy_helper

    d = int(layers[0][1][0].shape[1])
    nodes, inits = [], []

    def const(name: str, value: np.ndarray) -> str:
        inits.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    x = "obs"
    if norm is not None:
        mean, std, clip = norm
        nodes += [
            helper.make_node("Cast", ["obs"], ["obs64"], to=TensorProto.DOUBLE),
            helper.make_node("Sub", ["obs64", const("mean", mean)], ["centred"]),
            helper.make_node("Div", ["centred", const("std", std)], ["scaled"]),
            helper.make_node(
                "Clip", ["scaled", const("clip_lo", np.float64(-clip)), const("clip_hi", np.float64(clip))], ["clipped"]
            ),
            helper.make_node("Cast", ["clipped"], ["x0"], to=TensorProto.FLOAT),
        ]
        x = "x0"
    for i, (f, args) in enumerate(layers):
        out = f"h{i}"
        if f is th.nn.functional.linear:
            w, b = (a.detach().cpu().numpy().astype(np.float32) for a in args)
            nodes.append(helper.make_node("Gemm", [x, const(f"w{i}", w), const(f"b{i}", b)], [out], transB=1))
        else:
            nodes += _onnx_tanh(x, out) if f is th.tanh else [helper.make_node("Relu", [x], [out])]
        x = out
    nodes += [
        helper.make_node("Min", [x, const("high", bounds[1])], ["capped"]),
        helper.make_node("Max", ["capped", const("low", bounds[0])], ["actions"]),
    ]
    graph = helper.make_graph(
        nodes,
        "brake_policy",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["n", d])],
        [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["n", len(bounds[0])])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="aircraft-brake-gym")
    model.ir_version = 8
    onnx.checker.check_model(model)
    return model


def export_policy(model_zip: str | Path, out: str | Path, vecnormalize: str | Path | None = None) -> Path:
    """Write the deterministic actor of the SB3 model ``model_zip`` (its normalization included) to
    ``out``: TorchScript for ``.pt``/``.ts``, ONNX for ``.onnx`` (needs the ``[onnx]`` extra), plus
    ``<out>.json`` (action mode, env version, observation settings); both written atomically.
    Only MLP actor-critic models with a Gaussian action (PPO, A2C) are supported."""
    out = Path(out)
    if out.suffix not in (".pt", ".ts", ".onnx"):
        raise ValueError(f"export_policy: {out} must end in .pt, .ts (TorchScript) or .onnx")
    pol, layers, norm, bounds = _parts(model_zip, vecnormalize)
    if out.suffix == ".onnx":
        try:
            model = _onnx_model(layers, norm, bounds)
        except ImportError:
            raise ValueError("export_policy: ONNX export needs onnx (pip install 'aircraft-brake-gym[onnx]')") from None
        atomic_write_bytes(out, model.SerializeToString())
    else:
        import io

        import torch as th

        buf = io.BytesIO()
        with warnings.catch_warnings():  # torch.jit is deprecated for new code, still the file format
            warnings.simplefilter("ignore", DeprecationWarning)
            th.jit.save(th.jit.script(_torch_module(layers, norm, bounds)), buf)
        atomic_write_bytes(out, buf.getvalue())
    meta = {"source": str(model_zip), "action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs}
    write_json(out.with_name(out.name + ".json"), meta)
    return out
