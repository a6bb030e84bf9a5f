"""The safety-cost channel (brake_env.cost) and the PPO-Lagrangian layer (train.lagrangian)."""

from __future__ import annotations

import json
import signal

import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from brake_env.cost import COST, CostSpec
from brake_env.env import AircraftBrakeEnv
from brake_env.params import SimulationParams
from brake_env.vector import AircraftBrakeVectorEnv


def _fly(env, policy, **reset):
    """One landing: the step costs and the last step's info."""
    obs, info = env.reset(**reset)
    assert info["cost"] == 0.0
    costs = []
    while True:
        obs, _, te, tr, info = env.step(policy(obs))
        costs.append(info["cost"])
        assert isinstance(info["cost"], float) and info["cost"] >= 0.0
        if te or tr:
            return np.array(costs), info


@pytest.mark.parametrize("scenario", ["light/ice", "heavy/wet_asphalt"])
def test_full_brake_lock_costs_one_on_the_lock_step(scenario):
    """`brake eval --policy full`: the wheel locks; the lock step costs 1 (+ its high-slip time),
    and the landing's cost is the sum of its step costs, the records carry it."""
    from train.evaluation import evaluate

    env = AircraftBrakeEnv(version=1, scenario=scenario)
    costs, info = _fly(env, lambda o: np.ones(1, np.float32), seed=0)
    land, dt = info["landing"], env.sim.control_period
    assert info["end_reason"] == "locked" and land["locked"]
    assert costs[-1] == 1.0 + dt  # (the lock step is above slip 0.3 too)
    assert (costs[:-1] < 1.0).all()
    assert land["cost_terms"] == {"lock": 1.0, "overrun": 0.0, "high_slip": land["time_above_high_slip_s"]}
    assert land["cost"] == pytest.approx(costs.sum(), rel=1e-12)
    assert land["cost"] == sum(land["cost_terms"].values()) >= 1.0
    rec = evaluate("full", scenario, 0)[0][0]  # (the batched path's records)
    assert rec["cost"] == land["cost"] and rec["cost_lock"] == 1.0


def test_pid_landing_costs_its_seconds_above_high_slip():
    """The PID never locks: its landing's cost is its time above slip 0.3 (8.5 s on light/ice, v1)."""
    from train.policies import load_policy

    pol = load_policy("pid")
    env = pol.make_env()
    pol.reset()
    costs, info = _fly(env, pol, seed=0, options={"scenario": "light/ice"})
    land = info["landing"]
    assert not land["locked"] and not land["overrun"] and land["time_above_high_slip_s"] > 1.0
    assert set(np.unique(costs)) <= {0.0, 0.01}  # dt_ctrl per step above 0.3
    assert land["cost"] == land["time_above_high_slip_s"] == pytest.approx(costs.sum(), rel=1e-12)


def test_overrun_and_lock_costs_equal_in_single_vector_and_adapter():
    """A 5 m runway: every landing overruns (cost 1 on that step); hard braking locks. The vector env
    (both autoreset modes) and the SB3 adapter give the single env's costs bit for bit."""
    from train.sb3_vec import BrakeSB3VecEnv

    sim = SimulationParams(max_time=0.4, runway_length=5.0)
    n, T, seed = 3, 90, 7
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 0.4, (T, n, 1)).astype(np.float32)
    acts[:, 0] = 1.0  # sub-env 0 locks
    singles = [AircraftBrakeEnv(sim=sim) for _ in range(n)]
    for i, e in enumerate(singles):
        e.reset(seed=seed + i)
    want, overruns, locks = np.zeros((T, n)), 0, 0
    for t in range(T):
        for i, e in enumerate(singles):
            _, _, te, tr, info = e.step(acts[t, i])
            want[t, i] = info["cost"]
            if te or tr:
                land = info["landing"]
                assert land["cost_terms"]["overrun"] == float(land["overrun"])
                overruns += land["overrun"]
                locks += land["locked"]
                e.reset()
    assert overruns >= n and locks >= 1 and (want >= 1.0).sum() >= overruns + locks
    same = AircraftBrakeVectorEnv(n, sim=sim, autoreset_mode=AutoresetMode.SAME_STEP)
    _, info = same.reset(seed=seed)
    assert info["_cost"].all() and not info["cost"].any()
    got = np.array([same.step(acts[t])[4]["cost"] for t in range(T)])
    np.testing.assert_array_equal(got, want)
    adapter = BrakeSB3VecEnv(n, seed=seed, sim=sim)
    adapter.reset()
    got = np.array([[info["cost"] for info in adapter.step(acts[t])[3]] for t in range(T)])
    np.testing.assert_array_equal(got, want)


def test_compiled_step_cost_is_the_cost_specs():
    """The env's compiled cost (brake_env.kernels.step_cost, COST_WEIGHTS) has CostSpec.step_cost's
    operations: the same float for locks, overruns and high-slip time, alone and together."""
    from brake_env import kernels as K
    from brake_env.cost import COST_WEIGHTS

    assert COST_WEIGHTS.tolist() == [COST.lock, COST.overrun, COST.high_slip_per_s]
    spec = CostSpec(lock=0.7, overrun=1.3, high_slip_per_s=2.9)
    w = np.array([spec.lock, spec.overrun, spec.high_slip_per_s])
    for status in (K.RUNNING, K.LOCKED, K.STOPPED):
        for overran in (0.0, 1.0):
            for high in (0.0, 0.01, 0.1 / 3):
                got = K.step_cost(w, status, overran, high)
                assert got == spec.step_cost(status == K.LOCKED, overran, high)


def test_cost_spec_checks_its_weights():
    assert COST == CostSpec(1.0, 1.0, 1.0) and COST.high_slip == 0.3
    for bad in (-1.0, float("nan"), float("inf"), True, "1"):
        with pytest.raises(ValueError, match="CostSpec.lock"):
            CostSpec(lock=bad)


# ---- the Lagrangian layer ----------------------------------------------------------------------
class _ScriptedVec:
    """Builds a VecEnv whose steps return scripted rewards, costs and dones."""

    @staticmethod
    def make(script):
        import gymnasium as gym
        from stable_baselines3.common.vec_env import VecEnv

        class Scripted(VecEnv):
            def __init__(self):
                box = gym.spaces.Box(-1, 1, (1,), np.float32)
                super().__init__(2, box, box)
                self.t = 0

            def reset(self):
                return np.zeros((2, 1), np.float32)

            def step_async(self, actions):
                pass

            def step_wait(self):
                r, c, d = script[self.t]
                self.t += 1
                infos = [{"cost": float(ci)} for ci in c]
                return np.zeros((2, 1), np.float32), np.asarray(r, np.float32), np.asarray(d), infos

            def close(self):
                pass

            def get_attr(self, name, indices=None):
                return [None, None]

            def set_attr(self, name, value, indices=None):
                pass

            def env_method(self, name, *args, indices=None, **kw):
                return [None, None]

            def env_is_wrapped(self, cls, indices=None):
                return [False, False]

        return Scripted()


def _callback(venv, cost_limit, lr):
    from types import SimpleNamespace

    from stable_baselines3.common.logger import Logger

    from train.lagrangian import LagrangianCallback

    cb = LagrangianCallback(venv, cost_limit, lr)
    cb.model = SimpleNamespace(logger=Logger(None, []))
    return cb


def _rollout(venv, steps):
    venv.reset()
    return [venv.step(np.zeros((2, 1), np.float32)) for _ in range(steps)]


def test_lambda_rises_above_the_cost_limit_and_stays_zero_below():
    from train.lagrangian import LagrangianReward

    # sub-env 0 finishes a landing of cost 3 (steps 0-1), sub-env 1 one of cost 1 (step 2): mean 2
    script = [([1.0, 0.5], [2.0, 0.0], [False, False]), ([1.0, 0.5], [1.0, 0.5], [True, False]),
              ([0.0, 0.5], [0.0, 0.5], [False, True])]  # fmt: skip
    venv = LagrangianReward(_ScriptedVec.make(script), lam=0.0)
    cb = _callback(venv, cost_limit=0.5, lr=0.1)
    out = _rollout(venv, 3)
    np.testing.assert_array_equal(out[0][1], [1.0, 0.5])  # lambda 0: the env's reward
    cb.on_rollout_end()
    assert cb.lam == pytest.approx(0.1 * (2.0 - 0.5)) and venv.lam == cb.lam
    log = cb.logger.name_to_value
    assert log["train/lambda"] == cb.lam and log["train/episode_cost"] == 2.0
    lam = venv.lam
    venv.venv.t = 0
    out = _rollout(venv, 1)  # the next rollout: penalized, scaled by 1 + lambda
    np.testing.assert_allclose(out[0][1], [(1.0 - lam * 2.0) / (1 + lam), 0.5 / (1 + lam)], rtol=1e-6)
    assert out[0][1].dtype == np.float32
    # below the limit from lambda 0: stays 0
    venv = LagrangianReward(_ScriptedVec.make(script), lam=0.0)
    cb = _callback(venv, cost_limit=5.0, lr=0.1)
    _rollout(venv, 3)
    cb.on_rollout_end()
    assert cb.lam == 0.0 and cb.logger.name_to_value["train/episode_cost"] == 2.0
    # a rollout where no landing finished leaves lambda as it was
    venv = LagrangianReward(_ScriptedVec.make(script), lam=0.7)
    cb = _callback(venv, cost_limit=0.0, lr=0.1)
    _rollout(venv, 1)
    cb.on_rollout_end()
    assert cb.lam == 0.7 and "train/episode_cost" not in cb.logger.name_to_value


def test_lagrangian_arguments_are_checked():
    from train.lagrangian import LagrangianReward, check_lagrangian

    for args, field in (((-1.0,), "cost_limit"), ((0.5, 0.0), "lagrangian_lr"), ((0.5, 0.1, -0.1), "lagrangian_init"),
                        ((float("nan"),), "cost_limit")):  # fmt: skip
        with pytest.raises(ValueError, match=field):
            check_lagrangian(*args)
    venv = LagrangianReward(_ScriptedVec.make([([0, 0], [0, 0], [False, False])]))
    venv.venv.step_wait = lambda: (np.zeros((2, 1)), np.zeros(2, np.float32), np.zeros(2, bool), [{}, {}])
    with pytest.raises(ValueError, match="no 'cost'"):
        venv.step(np.zeros((2, 1)))


def test_validation_takes_the_normalization_through_the_lagrangian_wrapper():
    """The training stack has LagrangianReward between VecNormalize and VecMonitor, the validation
    stack not: the statistics still reach the validation env (SB3's sync_envs_normalization asserts)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from train.callbacks import sync_normalization
    from train.lagrangian import LagrangianReward
    from train.sb3_vec import BrakeSB3VecEnv

    train_env = VecNormalize(LagrangianReward(VecMonitor(BrakeSB3VecEnv(2, seed=0))))
    train_env.reset()
    for _ in range(3):
        train_env.step(np.ones((2, 1), np.float32))
    val = VecNormalize(VecMonitor(BrakeSB3VecEnv(2)), training=False, norm_reward=False)
    sync_normalization(train_env, val)
    np.testing.assert_array_equal(val.obs_rms.mean, train_env.obs_rms.mean)
    assert val.obs_rms is not train_env.obs_rms and val.ret_rms.count == train_env.ret_rms.count


@pytest.mark.sb3
def test_brake_train_cost_limit_records_settings_and_resume_keeps_lambda(tmp_path, monkeypatch, capsys):
    """A 512-step constrained training, Ctrl-C after 300 steps (a checkpoint), then --resume: the
    settings are in model.json and the resumed run starts from the checkpoint's lambda."""
    from stable_baselines3.common.callbacks import BaseCallback

    import train.lagrangian as lg
    import train.training as ta
    from train.cli.train import main as train_main

    class CtrlC(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 300:
                signal.raise_signal(signal.SIGINT)
            return True

    starts = []
    monkeypatch.setattr(ta, "_progress_callback", lambda total: CtrlC())
    monkeypatch.setattr(lg.LagrangianCallback, "_on_training_start", lambda self: starts.append(self.lam))
    out = tmp_path / "agent"
    cfg = tmp_path / "ppo_tiny.yml"  # rollouts of 2 x 64 steps: lambda is updated before the Ctrl-C
    cfg.write_text("brake_env/AircraftBrake-v1:\n  n_envs: 2\n  n_timesteps: 512\n  normalize: true\n"
                   "  n_steps: 64\n  batch_size: 64\n")  # fmt: skip
    argv = ["--config", str(cfg), "--scenarios", "light/dry_asphalt", "--out", str(out),
            "--eval-every", "512", "--val-landings", "1", "--checkpoint-every", "0"]  # fmt: skip
    lagr = ["--cost-limit", "0", "--lagrangian-lr", "0.2", "--lagrangian-init", "0.3"]
    assert train_main([*argv, *lagr]) == 130
    capsys.readouterr()
    ck = json.loads((out / "checkpoint" / "model.json").read_text())
    assert ck["settings"]["cost_limit"] == 0.0 and ck["settings"]["lagrangian_lr"] == 0.2
    assert ck["settings"]["lagrangian_init"] == 0.3 and ck["lagrangian"]["lambda"] > 0.3  # (locks: it rose)
    with pytest.raises(SystemExit) as e:  # a contradicting budget on resume: one line, exit 2
        train_main(["--resume", "--out", str(out), "--cost-limit", "1", "--no-progress"])
    code = e.value.code
    assert code == 2 and "--cost-limit 1.0 contradicts" in capsys.readouterr().err
    assert train_main(["--resume", "--out", str(out), "--no-progress"]) == 0
    assert starts == [0.3, ck["lagrangian"]["lambda"]]  # the resumed run went on from the checkpoint's lambda
    meta = json.loads((out / "model.json").read_text())
    assert meta["status"] == "complete" and meta["settings"]["cost_limit"] == 0.0 and meta["settings"]["normalize"]
    assert [h["timesteps"] for h in meta["eval_history"]] == [512]  # (validation beside the wrapper)
    assert all(h["mean_cost"] >= 0.0 for h in meta["eval_history"])
    assert meta["lagrangian"]["lambda"] >= ck["lagrangian"]["lambda"]  # (limit 0: lambda never falls)
    assert "mean cost" in capsys.readouterr().out
    ev = json.loads((out / "evaluation.json").read_text())
    assert ev["agent"]["records"][0]["cost"] >= 0.0 and "mean_cost" in ev["agent"]["summary"]


def test_brake_train_lagrangian_flags_are_checked(tmp_path, capsys):
    from train.cli.train import main as train_main

    base = ["--out", str(tmp_path / "a"), "--timesteps", "64", "--no-progress"]
    for extra, msg in ((["--lagrangian-lr", "0.1"], "--lagrangian-lr needs --cost-limit"),
                       (["--cost-limit", "-1"], "--cost-limit"), (["--cost-limit", "nan"], "--cost-limit"),
                       (["--cost-limit", "1", "--lagrangian-lr", "0"], "--lagrangian-lr"),
                       (["--cost-limit", "1", "--algo", "SAC"], "on-policy")):  # fmt: skip
        with pytest.raises(SystemExit) as e:
            train_main([*base, *extra])
        err = capsys.readouterr().err.strip().splitlines()
        assert e.value.code == 2 and len(err) == 1 and msg in err[-1], err
    assert not (tmp_path / "a" / "model.zip").exists()
