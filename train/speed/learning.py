"""``brake speed``'s learning rows: PPO through the SB3 adapter (every action mode, the tuned
recipe, RecurrentPPO), the validation passes, SBX against SB3."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import asdict

from ..algos import no_log_folder
from .base import Figure, _best_times


# ---- 3. PPO through SB3 -------------------------------------------------------------------
def bench_ppo(quick: bool) -> list[Figure]:
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    import brake_env
    from train.sb3_vec import BrakeSB3VecEnv

    n_steps = 32 if quick else 64
    rollouts = 1 if quick else 3
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # brake-train's default: small MLPs, no oversubscription with the env

    def steps_per_s(venv) -> float:
        n = venv.num_envs
        model = PPO(
            "MlpPolicy",
            venv,
            n_steps=n_steps,
            batch_size=n * n_steps // 4,
            n_epochs=4,
            seed=0,
            device="cpu",
            verbose=0,
        )
        no_log_folder(model)
        model.learn(n * n_steps)  # warm-up rollout and update
        best = 0.0
        for _ in range(1 if quick else 2):
            t0, s0 = time.perf_counter(), model.num_timesteps
            model.learn(rollouts * n * n_steps, reset_num_timesteps=False)
            best = max(best, (model.num_timesteps - s0) / (time.perf_counter() - t0))
        venv.close()
        return best

    dummy = steps_per_s(DummyVecEnv([lambda: gym.make(brake_env.ENV_ID) for _ in range(8)]))
    out = [
        Figure(
            "PPO DummyVecEnv(8 single envs)",
            dummy,
            "steps/s",
            note=f"n_steps={n_steps}, n_epochs=4, 4 minibatches per epoch, MlpPolicy, CPU, 1 torch thread",
        )
    ]
    for k in (8, 64):
        v = steps_per_s(BrakeSB3VecEnv(k, seed=0))
        out.append(
            Figure(
                f"PPO adapter {k} envs",
                v,
                "steps/s",
                "PPO DummyVecEnv(8 single envs)",
                dummy,
                v / dummy,
                "same PPO settings; target ratio >= 2 at 64 envs" if k == 64 else "same PPO settings",
            )
        )
    # the agent configurations of v1 at the direct configuration's scale (64 envs), in this run:
    # the PID under the agent and the drawn brake ages inside the batched adapter
    from stable_baselines3.common.env_util import make_vec_env

    from train.envs import make_env

    age = {"low": 0.0, "high": 0.9, "every": 5}
    direct = steps_per_s(BrakeSB3VecEnv(64, seed=0, version=1))
    out.append(Figure("PPO v1 direct, adapter 64 envs", direct, "steps/s", note="the reference of the rows below"))
    configs = [("slip", {"action_mode": "slip"}), ("residual", {"action_mode": "residual"}),
               ("direct + brake age", {"brake_age": age}),
               ("direct + health obs + brake age", {"brake_age": age, "health_obs": True})]  # fmt: skip
    for name, kw in configs[:1] if quick else configs:
        v = steps_per_s(BrakeSB3VecEnv(64, seed=0, version=1, **kw))
        out.append(Figure(f"PPO v1 {name}, adapter 64 envs", v, "steps/s", "PPO v1 direct, adapter 64 envs",
                          direct, v / direct, "same PPO settings; target ratio >= 0.8"))  # fmt: skip
    out += _ppo_direct_recipe(quick)
    if not quick:
        out += _recurrent_vs_ppo()
    if not quick:  # what the slip configuration trained on before: a DummyVecEnv of wrapped single envs
        v = steps_per_s(make_vec_env(lambda: make_env("slip", "v1"), n_envs=64, seed=0))
        out.append(Figure("PPO v1 slip, DummyVecEnv 64 envs", v, "steps/s", "PPO v1 direct, adapter 64 envs",
                          direct, v / direct, "the wrappers over single envs (before the batched modes)"))  # fmt: skip
    torch.set_num_threads(threads)
    return out


def _ppo_direct_recipe(quick: bool) -> list[Figure]:
    """``brake train --action-mode direct``'s recipe (``ppo_direct.yml``: 64 envs, VecNormalize,
    n_steps 64, batch 1024, 10 epochs) with the multi-tensor optimizer steps ``brake train`` uses
    (:mod:`train.optim`) against SB3's default loop, the two models taking turns (best of two
    rounds); their parameters are compared afterwards (the same updates, bit for bit)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config, schedules
    from train.optim import use_foreach
    from train.sb3_vec import BrakeSB3VecEnv

    hp = schedules(dict(load_config("ppo_direct").hyperparams))

    def model(fast: bool):  # (constructing one seeds torch's global generator: build it just before it learns)
        venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(64, seed=0, version=1)), gamma=hp.get("gamma", 0.99))
        m = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp)
        no_log_folder(m)
        if fast:
            use_foreach(m)
        return m

    params, rates, trained = [], [], []
    for fast in (False, True):  # the same updates: rollouts of each, one model after the other
        m = model(fast)
        t0 = time.perf_counter()
        m.learn(4096 if quick else 2 * 4096)
        rates.append(m.num_timesteps / (time.perf_counter() - t0))
        params.append(torch.cat([p.detach().flatten() for p in m.policy.parameters()]))
        trained.append(m)
    same = torch.equal(*params)
    if quick:  # (the rates of the one rollout each above)
        loop, fast, models = *rates, trained
    else:  # the timing: two fresh models taking turns
        for m in trained:
            m.get_env().close()
        models = [model(False), model(True)]
        loop, fast = _learn_rates(models, 4096, 4 * 4096, 2)
    opt = models[0].policy.optimizer  # one Adam step of the recipe's policy (its last gradients), alone, both ways

    def step(n: int, foreach: bool = False) -> None:
        for g in opt.param_groups:
            g["foreach"] = foreach
        for _ in range(n):
            opt.step()

    n = 200 if quick else 2000
    step_loop, step_fast = (1e6 * t for t in _best_times([(step, n), (lambda k: step(k, True), n)], 5))
    for m in models:
        m.get_env().close()
    return [
        Figure("PPO v1 direct recipe (ppo_direct.yml), adapter 64 envs, SB3's loop optimizer", loop, "steps/s",
               note="n_steps 64, batch 1024, 10 epochs, VecNormalize, 1 torch thread: brake train before train.optim"),
        Figure("PPO v1 direct recipe (ppo_direct.yml), adapter 64 envs, foreach optimizer", fast, "steps/s",
               "SB3's loop optimizer, same recipe", loop, None if quick else fast / loop,
               f"brake train's optimizers (train.optim); parameters bit for bit the loop's: {same}"
               + ("; --quick: one rollout each, first-call costs included, no ratio" if quick else "")),
        Figure("Adam step of the direct recipe's policy, foreach", step_fast, "us", "the same step, SB3's loop",
               step_loop, step_fast / step_loop, "one optimizer step alone (40 per rollout of 4096 steps)"),
    ]  # fmt: skip


def _recurrent_vs_ppo() -> list[Figure]:
    """sb3-contrib's RecurrentPPO (``ppo_lstm_direct.yml``: 32 envs, 128 steps, batch 1024, 5
    epochs, a 64-unit LSTM) against PPO with the same rollout and update settings and network
    (no LSTM), on the batched adapter with VecNormalize, the two taking turns."""
    from sb3_contrib import RecurrentPPO
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config, schedules
    from train.optim import use_foreach
    from train.sb3_vec import BrakeSB3VecEnv

    cfg = load_config("ppo_lstm_direct")
    hp = schedules(dict(cfg.hyperparams))
    ff = {**hp, "policy_kwargs": {"net_arch": hp.get("policy_kwargs", {}).get("net_arch", [64, 64])}}
    models = []
    for cls, kw, policy in ((PPO, ff, "MlpPolicy"), (RecurrentPPO, hp, "MlpLstmPolicy")):
        venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(cfg.n_envs, seed=0, version=1, history=1)), gamma=0.99)
        m = cls(policy, venv, seed=0, device="cpu", verbose=0, **kw)
        no_log_folder(m)
        use_foreach(m)
        models.append(m)
    chunk = cfg.n_envs * int(hp.get("n_steps", 128))
    ppo, rec = _learn_rates(models, chunk, chunk, 2)
    for m in models:
        m.get_env().close()
    return [
        Figure("PPO, ppo_lstm_direct.yml's settings without the LSTM, adapter 32 envs", ppo, "steps/s",
               note="n_steps 128, batch 1024, 5 epochs, 64 x 64 MLP, VecNormalize, 1 torch thread"),
        Figure("RecurrentPPO, ppo_lstm_direct.yml, adapter 32 envs", rec, "steps/s", "PPO, same settings", ppo,
               rec / ppo, "64-unit LSTM: at this rate the direct recipe's 2M steps take 2M / value seconds per seed"),
    ]  # fmt: skip


# ---- 6b. validation passes ---------------------------------------------------------------------
def bench_validation(quick: bool) -> list[Figure]:
    """One validation pass (``train.validation.fly``, the 96 landings every ``--eval-every``
    training pass flies) of the shipped ``models/ppo_direct`` and ``models/ppo_direct_health``,
    against the loop before in the same run: ``model.predict`` on every step and every sub-env
    stepped until the last landing ends (the same landings, checked)."""
    from pathlib import Path

    import torch
    from stable_baselines3 import PPO

    from train.policies import load_policy
    from train.validation import _fly_reset, model_predictor, reset_validation, score, validation_vec_env

    out: list[Figure] = []
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # (brake train's default, as in its validation passes)
    try:
        for name in ("ppo_direct",) if quick else ("ppo_direct", "ppo_direct_health"):
            path = Path("models") / f"{name}.zip"
            if not path.exists():
                print(f"[validation: {path} not found, row skipped]", file=sys.stderr)
                continue
            pol = load_policy(str(path))
            model = PPO.load(str(path), device="cpu")  # (unpatched: predict walks the modules per call)
            settings = {"action_mode": pol.action_mode, "env": pol.env, **pol.env_kwargs, "normalize": False}
            venv = validation_vec_env(settings)

            def run(predict, park, venv=venv, norm=pol.normalize):
                t0 = time.perf_counter()
                lands = _fly_reset(lambda o, st, start: predict(norm(o), st, start), venv, reset_validation(venv), park)
                return time.perf_counter() - t0, json.dumps(score(lands), sort_keys=True)

            def before(o, st, start, model=model):
                return model.predict(o, state=st, episode_start=start, deterministic=True)

            t_ref, ref = run(before, False)
            t_new, new = run(model_predictor(model), True)
            n = venv.num_envs
            out.append(Figure(
                f"validation pass ({n} landings), {name}", n / t_new, "landings/s",
                "the loop before (model.predict, no parking)", n / t_ref, t_ref / t_new,
                f"ratio = speed-up; {t_new:.2f} s vs {t_ref:.2f} s; "
                + ("identical landings" if new == ref else "LANDINGS DIFFER"),
            ))  # fmt: skip
            venv.close()
    finally:
        torch.set_num_threads(threads)
    return out


# ---- 8. SBX (JAX) against SB3 --------------------------------------------------------------------
_SBX_CHILD = "import json; from train.speed import sbx_figures; print(json.dumps(sbx_figures()))"


def bench_sbx(quick: bool) -> list[Figure]:
    """SBX's SAC and PPO (JAX) against SB3's (PyTorch, 1 thread as ``brake train``), the same
    settings on the batched adapter with VecNormalize, each pair measured in one child process
    (jax must not share a process with the Ray row's local instance). Skipped by ``--quick``:
    compiling the JAX updates is most of a short run."""
    import importlib.util

    if quick:
        print("[sbx: skipped by --quick (the JAX updates compile for seconds)]", file=sys.stderr)
        return []
    if importlib.util.find_spec("sbx") is None:
        print("[sbx: skipped, SBX not installed (pip install 'aircraft-brake-gym[sbx]')]", file=sys.stderr)
        return []
    r = subprocess.run([sys.executable, "-c", _SBX_CHILD], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"the SBX measurement failed:\n{r.stderr[-3000:]}")
    return [Figure(**d) for d in json.loads(r.stdout.strip().splitlines()[-1])]


def _learn_rates(models: list, warm: int, chunk: int, rounds: int) -> list[float]:
    """Best steps/s of ``model.learn(chunk)`` for each model after a ``warm``-step warm-up (the
    replay buffer past ``learning_starts``, the updates compiled), the models taking turns."""
    for m in models:
        m.learn(warm)
    best = [0.0] * len(models)
    for _ in range(rounds):
        for j, m in enumerate(models):
            t0, s0 = time.perf_counter(), m.num_timesteps
            m.learn(chunk, reset_num_timesteps=False)
            best[j] = max(best[j], (m.num_timesteps - s0) / (time.perf_counter() - t0))
    return best


def sbx_figures() -> list[dict]:
    """The figures of :func:`bench_sbx` (run in its child process): SAC with SB3's defaults at 64
    envs and with ``sac_direct.yml``'s settings, PPO with ``ppo_direct.yml``'s."""
    import sbx
    import stable_baselines3 as sb3
    import torch
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.agent_config import load_config
    from train.sb3_vec import BrakeSB3VecEnv

    torch.set_num_threads(1)  # brake-train's default

    def pair(name: str, cfg: str, n: int, hp: dict, warm: int, chunk: int, note: str) -> dict:
        models = []
        for cls in (getattr(sb3, name), getattr(sbx, name)):
            venv = VecNormalize(VecMonitor(BrakeSB3VecEnv(n, seed=0, version=1)), gamma=0.99)
            models.append(cls("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **hp))
            no_log_folder(models[-1])
        ref, v = _learn_rates(models, warm, chunk, 2)
        label = f"SBX {name} vs SB3 {name}, {cfg}, adapter {n} envs"
        return asdict(Figure(label, v, "steps/s", f"SB3 {name}, same settings", ref, v / ref, note))

    sac = dict(load_config("sac_direct").hyperparams)
    ppo = dict(load_config("ppo_direct").hyperparams)
    starts = {"learning_starts": 1024}  # (the measurement's warm-up; sac_direct's is 10000)
    xla = "XLA's default threads"
    return [
        pair("SAC", "SB3's defaults (1 gradient step per vec step)", 64, {**starts, "buffer_size": 100_000},
             4096, 6400, f"batch 256, train_freq 1, gradient_steps 1, VecNormalize; torch 1 thread, {xla}"),
        pair("SAC", "sac_direct.yml", 16, {**sac, **starts}, 2048, 1600,
             f"train_freq 1, gradient_steps 4 per 16 transitions, batch 256; torch 1 thread, {xla}"),
        pair("PPO", "ppo_direct.yml", 64, ppo, 4096, 3 * 4096,
             f"n_steps 64, batch 1024, 10 epochs; torch 1 thread, {xla}"),
    ]  # fmt: skip
