"""Offline RL example: behaviour cloning of a ``brake dataset`` dataset, one policy per training seed.

    brake dataset --policy pid --landings 200 --out brake/pid-v0
    python examples/bc_from_dataset.py --dataset brake/pid-v0 --seeds 3 --out results/bc

A small MLP (two hidden layers of 64, tanh output) regresses the dataset's actions on its
observations (mean squared error, Adam, a few seconds on a CPU). Training seed k is saved as the
TorchScript file ``OUT/seed<k>.pt`` (the observation batch ``float32 [n, obs_dim]`` in, actions
``[n, 1]`` out) with ``OUT/seed<k>.pt.json`` beside it (action mode, env version, observation
history: what :func:`train.policies.load_policy` reads), so ``brake eval --policy OUT/seed0.pt``
and ``brake benchmark --models OUT`` judge it. Each seed is then evaluated here on the 32 test
scenarios with :func:`train.evaluation.evaluate` (one landing each, a new brake).
"""

from __future__ import annotations

import argparse
import io
import os
import time
from pathlib import Path

import numpy as np


def load_arrays(dataset_id: str, root: str | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
    """(observations [N, obs_dim], actions [N, 1], the dataset's ``brake`` metadata): every step of
    every episode, the observation it acted on and the action it took."""
    import minari

    if root is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(root)
    ds = minari.load_dataset(dataset_id)
    obs, act = [], []
    for ep in ds.iterate_episodes():
        obs.append(ep.observations[:-1])  # (the last observation is the landing's end: no action)
        act.append(ep.actions)
    return np.concatenate(obs).astype(np.float32), np.concatenate(act).astype(np.float32), ds.storage.metadata["brake"]


def train_bc(obs: np.ndarray, act: np.ndarray, seed: int, steps: int = 1500, batch: int = 1024, hidden: int = 64):
    """A TorchScript MLP fitted to (obs, act) by ``steps`` Adam steps on random minibatches."""
    import torch as th

    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    mean = th.tensor(obs.mean(0))
    std = th.tensor(obs.std(0) + 1e-6)

    class BC(th.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.register_buffer("mean", mean)
            self.register_buffer("std", std)
            self.net = th.nn.Sequential(
                th.nn.Linear(obs.shape[1], hidden),
                th.nn.Tanh(),
                th.nn.Linear(hidden, hidden),
                th.nn.Tanh(),
                th.nn.Linear(hidden, 1),
                th.nn.Tanh(),  # actions in [-1, 1]
            )

        def forward(self, x):
            return self.net((x - self.mean) / self.std)

    model = BC()
    opt = th.optim.Adam(model.parameters(), lr=3e-3)
    X, Y = th.from_numpy(obs), th.from_numpy(act)
    for _ in range(steps):
        i = th.from_numpy(rng.integers(len(X), size=min(batch, len(X))))
        loss = th.nn.functional.mse_loss(model(X[i]), Y[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
    model.eval()
    with th.no_grad():
        return th.jit.trace(model, X[:2]), float(loss)  # (a plain MLP: tracing records it whole)


def save_policy(module, path: Path, brake: dict) -> None:
    """``module`` as TorchScript at ``path`` and its settings in ``path.json``, each written atomically."""
    import torch as th

    from brake_env.files import atomic_write_bytes, write_json

    buf = io.BytesIO()
    th.jit.save(module, buf)
    atomic_write_bytes(path, buf.getvalue())
    history = brake.get("env_kwargs", {}).get("history")
    write_json(
        path.with_name(path.name + ".json"),
        {"action_mode": "direct", "env": brake["env"], **({"history": history} if history else {})},
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="brake/pid-v0", help="Minari dataset id (brake dataset --out)")
    ap.add_argument("--root", default=None, help="datasets folder (default: $MINARI_DATASETS_PATH, ~/.minari/datasets)")
    ap.add_argument("--seeds", type=int, default=3, help="training seeds 0..K-1, one policy each")
    ap.add_argument("--steps", type=int, default=1500, help="gradient steps per seed")
    ap.add_argument("--out", type=Path, default=Path("results/bc"), help="folder of the seed<k>.pt policies")
    ap.add_argument("--scenarios", default="all", help="test scenarios to evaluate on (brake eval --scenarios)")
    ap.add_argument("--no-eval", action="store_true", help="do not evaluate the policies on the test scenarios")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.steps < 1:
        ap.error("--seeds and --steps must be >= 1")
    from brake_env.cli import exit_unless_extra

    exit_unless_extra("dataset", "examples/bc_from_dataset.py")
    import torch as th

    th.set_num_threads(1)
    obs, act, brake = load_arrays(args.dataset, args.root)
    print(f"{args.dataset}: {len(obs)} steps of {brake['policy']} on {brake['env_id']} (split {brake['split']})")
    args.out.mkdir(parents=True, exist_ok=True)
    for k in range(args.seeds):
        t0 = time.perf_counter()
        module, loss = train_bc(obs, act, seed=k, steps=args.steps)
        path = args.out / f"seed{k}.pt"
        save_policy(module, path, brake)
        line = f"seed {k}: final loss {loss:.2e} ({time.perf_counter() - t0:.1f} s) -> {path}"
        if not args.no_eval:
            from train.evaluation import evaluate, summary_line

            _, summary = evaluate(str(path), scenarios=args.scenarios, seed=0)
            line += f"\n  test scenarios: {summary_line(summary)}"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
