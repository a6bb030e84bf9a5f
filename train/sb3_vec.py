"""Stable-Baselines3 ``VecEnv`` over the batched vector env (SB3 does not take Gymnasium vector envs).

>>> from train.sb3_vec import BrakeSB3VecEnv
>>> venv = BrakeSB3VecEnv(64, seed=0)                      # same kwargs as the single env
>>> from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
>>> venv = VecNormalize(VecMonitor(venv))
>>> # PPO("MlpPolicy", venv).learn(100_000)

It lives in ``train`` (formerly ``brake_env.sb3_vec``): the physics package imports no SB3.

The underlying :class:`~brake_env.vector.AircraftBrakeVectorEnv` runs in
``SAME_STEP`` autoreset mode, SB3's convention: the observation returned on
a terminal step is the reset observation of the next landing,
``infos[i]["terminal_observation"]`` the final one and
``infos[i]["TimeLimit.truncated"]`` is True when the landing hit the time limit
(not terminated). The terminal step's info also carries the single env's
``"end_reason"``, ``"landing"`` (summary), ``"brake_state"`` and ``"true_state"``;
``reset_infos[i]`` holds the reset info of the landing that starts. Every step's
``infos[i]["cost"]`` is the single env's safety cost of the step (:mod:`brake_env.cost`; 0.0 in
the reset infos), what :class:`train.lagrangian.LagrangianReward` reads.

Action modes: ``action_mode="slip"`` and ``"residual"`` put the reference PID under the agent
inside the adapter, bit for bit :class:`baselines.SlipReferenceWrapper` /
:class:`baselines.ResidualPIDWrapper` over the single env (the same compiled
:func:`baselines.pid.pid_update`, one call for all sub-envs: :func:`baselines.pid.pid_update_batch`;
the observation gains the PID's integrator and derivative term in v1). ``brake_age=`` draws every
sub-env's brake age as :class:`brake_env.wrappers.RandomBrakeAge` does, and ``health_obs=True``
(``hums=True``: the reports only) runs the monitor on every sub-env's landings with the code of
:class:`monitor.HUMSWrapper` (:class:`monitor.wrappers.LandingMonitor`): ``info["hums"]`` on a
landing's last step, ``reset_infos[i]["hums_interrupted"]`` for a landing cut short, [RUL, mu_b
estimate] appended to the observation. So every agent configuration trains on the compiled
batched path, as the direct one does.

Seeding follows SB3: ``venv.seed(s)`` then ``reset()`` seeds sub-env i with s + i,
which is the vector env's ``reset(seed=s)`` and the single env's ``reset(seed=s + i)``.
A plain ``reset()`` continues every brake campaign (new landings on the worn brakes).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from brake_env.kernels import N_OBS
from brake_env.vector import AircraftBrakeVectorEnv

ACTION_MODES = ("direct", "slip", "residual")


class BrakeSB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``num_envs`` landings stepped in one compiled call.

    Args:
        num_envs: number of sub-envs (or pass ``vec_env``).
        seed: if given, the first ``reset()`` seeds sub-env i with ``seed + i``.
        vec_env: an existing :class:`AircraftBrakeVectorEnv` in ``SAME_STEP`` mode.
        action_mode: ``"direct"`` (the servo current), ``"slip"`` or ``"residual"`` (the PID
            under the agent, as the wrappers of :mod:`baselines.wrappers`).
        slip_range, scale, pid, observe_pid_state: the wrappers' arguments (slip and residual
            modes).
        health_obs: the monitor on every sub-env, its [RUL, mu_b estimate] appended to the
            observation (``HUMSWrapper(health_obs=True)`` outermost); ``hums``: the monitor's
            reports in the infos without the observation.
        **env_kwargs: constructor arguments of the vector env (``scenario``, ``profile``,
            ``sim``, ``model``, ``parallel``, ``brake_age``, ``render_mode``, ...). With
            ``render_mode="rgb_array"``, ``render()`` and ``get_images()`` give sub-env 0's frame
            (SB3's ``VecVideoRecorder`` records it).
    """

    def __init__(
        self,
        num_envs: int | None = None,
        seed: int | None = None,
        vec_env: AircraftBrakeVectorEnv | None = None,
        action_mode: str = "direct",
        slip_range: tuple[float, float] = (0.0, 0.3),
        scale: float = 0.5,
        pid=None,
        observe_pid_state: bool | None = None,
        health_obs: bool = False,
        hums: bool = False,
        **env_kwargs: Any,
    ):
        if vec_env is None:
            if num_envs is None:
                raise ValueError("give num_envs or vec_env")
            vec_env = AircraftBrakeVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        elif env_kwargs or (num_envs is not None and num_envs != vec_env.num_envs):
            raise ValueError("with vec_env, pass no other constructor arguments")
        if vec_env.autoreset_mode is not AutoresetMode.SAME_STEP:
            raise ValueError("the SB3 adapter needs a vector env with autoreset_mode=SAME_STEP")
        if action_mode not in ACTION_MODES:
            raise ValueError(f"unknown action mode {action_mode!r}; expected one of {ACTION_MODES}")
        self.venv = vec_env
        self.action_mode = action_mode
        obs_space = vec_env.single_observation_space
        if action_mode != "direct":
            obs_space = self._setup_pid(vec_env, slip_range, scale, pid, observe_pid_state)
        self.health_obs = bool(health_obs)
        self._monitors = None
        if hums or health_obs:
            obs_space = self._setup_hums(vec_env, obs_space)
        super().__init__(vec_env.num_envs, obs_space, vec_env.single_action_space)
        self.render_mode = vec_env.render_mode
        self._actions: np.ndarray | None = None
        if seed is not None:
            self.seed(seed)

    # ---- the PID under the agent (slip and residual modes) -----------------------------
    def _setup_pid(self, vec_env, slip_range, scale, pid, observe_pid_state):
        """The wrappers' settings and checks (:mod:`baselines.wrappers`); returns the observation space."""
        import gymnasium as gym

        from baselines.pid import N_CSTATE, PIDParams
        from baselines.wrappers import N_PID_OBS

        n = vec_env.num_envs
        self.pid_params = pid or PIDParams(dt=vec_env.sim.control_period)
        self._g = self.pid_params.as_array()
        self._C = np.zeros((n, N_CSTATE))
        self._pid_obs = np.zeros((n, N_OBS), dtype=np.float32)
        self._pid_out = np.zeros(n)
        if self.action_mode == "slip":
            lo, hi = slip_range
            if not (0.0 <= lo < hi <= 1.0):
                raise ValueError(f"slip_range must satisfy 0 <= lo < hi <= 1, got {slip_range}")
            self.slip_range = (float(lo), float(hi))
        else:
            if not (np.isfinite(scale) and scale > 0):
                raise ValueError(f"scale must be finite and > 0, got {scale}")
            self.scale = float(scale)
            self._refs = np.full(n, self._g[0])
        self.observe_pid_state = bool(vec_env.version >= 1 if observe_pid_state is None else observe_pid_state)
        space = vec_env.single_observation_space
        if not self.observe_pid_state:
            return space
        lo = np.concatenate([space.low, -np.ones(N_PID_OBS, np.float32)])
        hi = np.concatenate([space.high, np.ones(N_PID_OBS, np.float32)])
        return gym.spaces.Box(lo, hi, lo.shape, np.float32)

    def _pid_extras(self, rows) -> np.ndarray:
        """The PID state the wrappers append to the observation, float32 (len(rows), 2)."""
        from baselines.pid import C_D, C_I

        c = self._C[rows]
        extra = np.stack([c[:, C_I], self._g[3] * c[:, C_D]], axis=1).astype(np.float32)
        return np.clip(extra, -1.0, 1.0)

    def _with_pid(self, obs: np.ndarray) -> np.ndarray:
        if self.action_mode == "direct" or not self.observe_pid_state:
            return obs
        return np.concatenate([obs, self._pid_extras(slice(None))], axis=1)

    def _env_actions(self, actions) -> np.ndarray:
        """The servo currents of the agent's slip references / residuals (the wrappers' ``action``)."""
        from baselines.pid import pid_update_batch
        from brake_env.env import numeric_action_array

        n = self.num_envs
        a = numeric_action_array(actions)
        if a.shape not in ((n, 1), (n,)):
            raise ValueError(f"actions must have shape ({n}, 1) or ({n},), got {a.shape}")
        a = a.reshape(n).astype(np.float64)
        if not np.isfinite(a).all():
            bad = np.flatnonzero(~np.isfinite(a))
            raise ValueError(f"actions must be finite; sub-envs {bad.tolist()} got {a[bad]}")
        a = np.minimum(1.0, np.maximum(-1.0, a))
        if self.action_mode == "slip":
            lo, hi = self.slip_range
            pid_update_batch(self._C, self._g, self._pid_obs, lo + 0.5 * (a + 1.0) * (hi - lo), self._pid_out)
            return self._pid_out.astype(np.float32)
        pid_update_batch(self._C, self._g, self._pid_obs, self._refs, self._pid_out)
        return np.minimum(1.0, np.maximum(-1.0, self._pid_out + self.scale * a)).astype(np.float32)

    # ---- the monitor on every sub-env (hums, health_obs) ----------------------------------
    def _setup_hums(self, vec_env, space):
        """One :class:`monitor.wrappers.LandingMonitor` per sub-env (the code of ``HUMSWrapper``);
        returns the observation space (with [RUL, mu_b estimate] appended for ``health_obs``)."""
        import gymnasium as gym

        from monitor.pipeline import HUMSPipeline
        from monitor.wrappers import LandingMonitor

        self._monitors = [LandingMonitor(HUMSPipeline(model=e.campaign.model)) for e in vec_env.envs]
        if not self.health_obs:
            return space
        return gym.spaces.Box(
            np.concatenate([space.low, [0.0, 0.0]]).astype(np.float32),
            np.concatenate([space.high, [1.0, 1.0]]).astype(np.float32),
            (space.shape[0] + 2,),
            np.float32,
        )

    def _samples(self) -> list[list[float]]:
        """Every sub-env's BCU sample of this control instant: (t, v_meas, omega_meas, P_meas, current)."""
        v = self.venv
        return np.column_stack([v.times, v.measurements, v.currents]).tolist()

    def _with_health(self, obs: np.ndarray) -> np.ndarray:
        if not self.health_obs:
            return obs
        health = np.stack([m.health for m in self._monitors])
        return np.concatenate([obs.astype(np.float32), health], axis=1).astype(np.float32)

    # ---- core ------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else list(seeds)
        opts = [dict(o or {}) for o in self._options]
        keys = set(opts[0])
        if any(set(o) != keys for o in opts[1:]):
            raise ValueError("BrakeSB3VecEnv: every sub-env's reset options must set the same keys")
        # SB3's options are one dict per sub-env: as the vector env's per-sub-env lists (a list value,
        # such as several faults for one wheel, stays that sub-env's own)
        per_env = {k: [o[k] for o in opts] for k in keys}
        mons = self._monitors
        if mons is not None:  # a landing cut short still wore the brake: the monitor sees it (as HUMSWrapper)
            cut_short = [(m.pending(), e.campaign.scenario.config) for m, e in zip(mons, self.venv.envs, strict=True)]
        idx, infos = self.venv.reset_core(seed, per_env or None)
        for i, info in zip(idx, infos, strict=True):
            self.reset_infos[i] = {**info, "cost": 0.0}
        self._reset_seeds()
        self._reset_options()
        if self.action_mode != "direct":
            self._C[idx] = 0.0
            self._pid_obs[:] = self.venv.obs
        if mons is not None:
            samples = self._samples()
            for i in idx:
                pending, config = cut_short[i]
                try:
                    cut = mons[i].process(config) if pending else None
                finally:
                    mons[i].begin(self.venv.envs[i].campaign.brake, samples[i])
                if cut is not None:
                    self.reset_infos[i] = {**self.reset_infos[i], "hums_interrupted": cut}
        return self._with_health(self._with_pid(self.venv.observations()))

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        venv = self.venv
        pid = self.action_mode != "direct"
        actions = self._env_actions(self._actions) if pid else self._actions
        ended, end_infos, resets, reset_infos, final_obs = venv.step_core(actions)
        if pid:
            if self.observe_pid_state and ended:  # the ended landings' last PID state, before the reset
                final_obs = [np.concatenate([fo, x]) for fo, x in zip(final_obs, self._pid_extras(ended), strict=True)]
            self._C[resets] = 0.0
            self._pid_obs[:] = venv.obs
        mons = self._monitors
        if mons is not None:
            samples, done_now = self._samples(), venv.ended_landings
            active = venv.active
            for i, m in enumerate(mons):
                if i not in done_now and active[i]:  # (a parked sub-env records nothing)
                    m.rows.append(tuple(samples[i]))
            for k, i in enumerate(ended):
                last, scenario, brake = done_now[i]
                m = mons[i]
                m.record(*last)
                end_infos[k]["hums"] = m.end(scenario.config, brake)
                if self.health_obs:
                    final_obs[k] = np.concatenate([np.asarray(final_obs[k], np.float32), m.health]).astype(np.float32)
            for i in resets:
                mons[i].begin(venv.envs[i].campaign.brake, samples[i])
        obs = self._with_health(self._with_pid(venv.observations()))
        rewards = venv.reward.astype(np.float32)
        dones = venv.status != 0
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if ended:
            for i, info, fo in zip(ended, end_infos, final_obs, strict=True):
                info["terminal_observation"] = fo
                info["TimeLimit.truncated"] = info["end_reason"] == "time_limit"
                infos[i] = info
            for i, rinfo in zip(resets, reset_infos, strict=True):
                self.reset_infos[i] = {**rinfo, "cost": 0.0}
        for info, c in zip(infos, venv.cost.tolist(), strict=True):
            info["cost"] = c  # (every step: the single env's info["cost"], brake_env.cost)
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> list[np.ndarray | None]:
        """Sub-env 0's frame, the only one drawn (``render_mode="rgb_array"``)."""
        return [self.venv.render()] if self.render_mode is not None else [None] * self.num_envs

    # ---- attribute access (on the single-env sub-envs) ----------------------------------
    def _subenvs(self, indices: VecEnvIndices) -> list:
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        if attr_name == "render_mode":  # (the adapter's: sub-env 0 draws for all of them)
            return [self.venv.render_mode] * len(self._get_indices(indices))
        return [getattr(e, attr_name) for e in self._subenvs(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for e in self._subenvs(indices):
            setattr(e, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        return [getattr(e, method_name)(*method_args, **method_kwargs) for e in self._subenvs(indices)]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def make_sb3_vec_env(num_envs: int, seed: int | None = None, **env_kwargs: Any) -> BrakeSB3VecEnv:
    """Shorthand for :class:`BrakeSB3VecEnv` ``(num_envs, seed, **env_kwargs)``."""
    return BrakeSB3VecEnv(num_envs, seed=seed, **env_kwargs)


__all__ = ["BrakeSB3VecEnv", "make_sb3_vec_env"]
