"""PPO in one file, CleanRL style (after CleanRL's ``ppo_continuous_action.py``), on the kit's batched
vector env, and the trained agent as a ``brake eval`` policy.

    python examples/cleanrl_ppo.py --total-timesteps 2000000 --num-envs 32   # train, save runs/.../agent.pt
    tensorboard --logdir runs                                                # the learning curves
    BRAKE_CLEANRL_AGENT=runs/<run>/agent.pt brake eval --policy examples/cleanrl_ppo.py:policy

Everything is here: the flags (a dataclass read by argparse), the seeding of Python, NumPy, torch and
the env, the rollout, generalized advantage estimation, the clipped surrogate objective, the
TensorBoard ``SummaryWriter`` (``charts/`` the landings, ``losses/`` the update), optional W&B
tracking (``--track``: ``sync_tensorboard``; ``WANDB_MODE=offline`` keeps it on disk). The env is
``gymnasium.make_vec("brake_env/AircraftBrake-v1", vectorization_mode="vector_entry_point")``:
K landings stepped in one compiled call (:class:`brake_env.vector.AircraftBrakeVectorEnv`), in
``SAME_STEP`` autoreset (a landing's last step returns the next landing's first observation, as the
loop below expects), observations normalized by their running mean and variance (saved with the
weights), rewards scaled (training only). ``policy`` (a factory: ``brake eval`` calls it) loads the agent from
``$BRAKE_CLEANRL_AGENT`` (default ``runs/cleanrl_ppo/agent.pt``) and acts with the mean action.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import random
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.optim as optim
from torch.distributions.normal import Normal

AGENT_ENV_VAR = "BRAKE_CLEANRL_AGENT"
DEFAULT_AGENT = "runs/cleanrl_ppo/agent.pt"


@dataclass
class Args:
    exp_name: str = "cleanrl_ppo"
    """the name of this experiment (the run folder is runs/<exp_name>, or --save-path's folder)"""
    seed: int = 1
    """seed of the experiment"""
    torch_deterministic: bool = True
    """torch.backends.cudnn.deterministic"""
    torch_threads: int = 1
    """torch CPU threads"""
    track: bool = False
    """track the run with Weights & Biases (sync_tensorboard)"""
    wandb_project_name: str = "aircraft-brake-gym"
    """the W&B project"""
    wandb_entity: str = ""
    """the W&B entity (team); empty: yours"""
    save_path: str = ""
    """where the agent is saved (default runs/<exp_name>/agent.pt)"""

    env_id: str = "brake_env/AircraftBrake-v1"
    """the id of the environment"""
    total_timesteps: int = 2_000_000
    """total timesteps of the experiment"""
    learning_rate: float = 3e-4
    """the learning rate of the optimizer"""
    num_envs: int = 32
    """the number of parallel landings (sub-envs of the vector env)"""
    num_steps: int = 256
    """the number of steps per sub-env per rollout"""
    anneal_lr: bool = True
    """anneal the learning rate linearly to 0"""
    gamma: float = 0.99
    """the discount factor gamma"""
    gae_lambda: float = 0.95
    """the lambda of generalized advantage estimation"""
    num_minibatches: int = 32
    """the number of mini-batches"""
    update_epochs: int = 10
    """the K epochs to update the policy"""
    norm_adv: bool = True
    """advantages normalization"""
    clip_coef: float = 0.2
    """the surrogate clipping coefficient"""
    clip_vloss: bool = True
    """a clipped loss for the value function"""
    ent_coef: float = 0.0
    """coefficient of the entropy"""
    vf_coef: float = 0.5
    """coefficient of the value function"""
    max_grad_norm: float = 0.5
    """the maximum norm for the gradient clipping"""
    target_kl: float = 0.0
    """the target KL divergence threshold (0: none)"""


def parse_args(argv: list[str] | None = None) -> Args:
    """The flags of :class:`Args` (``--total-timesteps 10000``; booleans as ``--anneal-lr/--no-anneal-lr``)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for f in dataclasses.fields(Args):
        flag = "--" + f.name.replace("_", "-")
        if f.type in (bool, "bool"):
            ap.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default)
        else:
            ap.add_argument(flag, type=type(f.default), default=f.default)
    return Args(**vars(ap.parse_args(argv)))


def make_envs(args: Args) -> gym.vector.VectorEnv:
    """The batched vector env in SAME_STEP autoreset, rewards scaled by gymnasium's NormalizeReward
    (gymnasium's NormalizeObservation takes only NEXT_STEP envs: :class:`ObsNormalizer` instead)."""
    import brake_env  # noqa: F401  (registers the env ids)

    envs = gym.make_vec(
        args.env_id, num_envs=args.num_envs, vectorization_mode="vector_entry_point", autoreset_mode="SameStep"
    )
    return gym.wrappers.vector.NormalizeReward(envs, gamma=args.gamma)


class ObsNormalizer:
    """Observations normalized by their running mean and variance (NormalizeObservation's rule)."""

    def __init__(self, shape: tuple[int, ...], mean=None, var=None):
        from gymnasium.wrappers.utils import RunningMeanStd

        self.rms = RunningMeanStd(shape=shape)
        if mean is not None:
            self.rms.mean, self.rms.var = np.asarray(mean, np.float64), np.asarray(var, np.float64)

    def __call__(self, obs: np.ndarray, update: bool = False) -> np.ndarray:
        if update:
            self.rms.update(obs)
        return ((obs - self.rms.mean) / np.sqrt(self.rms.var + 1e-8)).astype(np.float32)


def layer_init(layer: nn.Linear, std: float = np.sqrt(2), bias_const: float = 0.0) -> nn.Linear:
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int):
        super().__init__()
        self.critic = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 1), std=1.0),
        )
        self.actor_mean = nn.Sequential(
            layer_init(nn.Linear(obs_dim, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, 64)),
            nn.Tanh(),
            layer_init(nn.Linear(64, act_dim), std=0.01),
        )
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def get_action_and_value(self, x: torch.Tensor, action: torch.Tensor | None = None):
        action_mean = self.actor_mean(x)
        action_std = torch.exp(self.actor_logstd.expand_as(action_mean))
        probs = Normal(action_mean, action_std)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


def save_agent(path: Path, agent: Agent, normalizer: ObsNormalizer, args: Args) -> None:
    """The actor's weights and the observation statistics, written atomically."""
    from brake_env.files import atomic_open

    blob = {
        "actor_mean": agent.actor_mean.state_dict(),
        "obs_mean": np.asarray(normalizer.rms.mean),
        "obs_var": np.asarray(normalizer.rms.var),
        "obs_dim": int(normalizer.rms.mean.shape[0]),
        "env_id": args.env_id,
        "args": dataclasses.asdict(args),
    }
    with atomic_open(path, "wb") as f:
        torch.save(blob, f)


def train(args: Args) -> Path:
    """Train, log to TensorBoard under the run folder, save the agent; returns its path."""
    from torch.utils.tensorboard import SummaryWriter

    batch_size = int(args.num_envs * args.num_steps)
    minibatch_size = max(1, batch_size // args.num_minibatches)
    num_iterations = max(1, args.total_timesteps // batch_size)
    save_path = Path(args.save_path or f"runs/{args.exp_name}/agent.pt")
    run_dir = save_path.parent
    if args.track:
        import wandb

        wandb.init(
            project=args.wandb_project_name,
            entity=args.wandb_entity or None,
            sync_tensorboard=True,
            config=dataclasses.asdict(args),
            name=args.exp_name,
            dir=str(run_dir),
        )
    writer = SummaryWriter(str(run_dir / "tb"))
    writer.add_text(
        "hyperparameters",
        "|param|value|\n|-|-|\n" + "\n".join(f"|{k}|{v}|" for k, v in dataclasses.asdict(args).items()),
    )

    # seeding
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.backends.cudnn.deterministic = args.torch_deterministic
    torch.set_num_threads(args.torch_threads)
    device = torch.device("cpu")  # (a 64-64 MLP: the env, not the network, is the work)

    envs = make_envs(args)
    assert isinstance(envs.single_action_space, gym.spaces.Box), "only continuous action space is supported"
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    act_dim = int(np.prod(envs.single_action_space.shape))
    agent = Agent(obs_dim, act_dim).to(device)
    normalize = ObsNormalizer((obs_dim,))
    optimizer = optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    # storage
    obs = torch.zeros((args.num_steps, args.num_envs, obs_dim)).to(device)
    actions = torch.zeros((args.num_steps, args.num_envs, act_dim)).to(device)
    logprobs = torch.zeros((args.num_steps, args.num_envs)).to(device)
    rewards = torch.zeros((args.num_steps, args.num_envs)).to(device)
    dones = torch.zeros((args.num_steps, args.num_envs)).to(device)
    values = torch.zeros((args.num_steps, args.num_envs)).to(device)

    global_step = 0
    start_time = time.time()
    next_obs, _ = envs.reset(seed=args.seed)  # sub-env i: seed + i (a new brake each)
    envs.single_action_space.seed(args.seed)
    next_obs = torch.Tensor(normalize(next_obs, update=True)).to(device)
    next_done = torch.zeros(args.num_envs).to(device)

    for iteration in range(1, num_iterations + 1):
        if args.anneal_lr:
            frac = 1.0 - (iteration - 1.0) / num_iterations
            optimizer.param_groups[0]["lr"] = frac * args.learning_rate

        for step in range(args.num_steps):
            global_step += args.num_envs
            obs[step] = next_obs
            dones[step] = next_done
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
                values[step] = value.flatten()
            actions[step] = action
            logprobs[step] = logprob

            act = np.clip(action.cpu().numpy(), -1.0, 1.0)  # (the env clips too)
            next_obs_np, reward, terminations, truncations, infos = envs.step(act)
            next_done_np = np.logical_or(terminations, truncations)
            rewards[step] = torch.tensor(reward, dtype=torch.float32).to(device).view(-1)
            next_obs = torch.Tensor(normalize(next_obs_np, update=True)).to(device)
            next_done = torch.Tensor(next_done_np.astype(np.float32)).to(device)

            if "final_info" in infos:  # landings that ended: the kit's landing summary
                land = infos["final_info"]["landing"]
                for i in np.flatnonzero(infos["final_info"]["_landing"]):
                    writer.add_scalar("charts/episodic_return", land["return"][i], global_step)
                    writer.add_scalar("charts/episodic_length", land["stopping_time_s"][i], global_step)
                    writer.add_scalar("charts/stopped", float(land["stopped"][i]), global_step)
                    writer.add_scalar("charts/locked", float(land["locked"][i]), global_step)

        # bootstrap value if not done
        with torch.no_grad():
            next_value = agent.get_value(next_obs).reshape(1, -1)
            advantages = torch.zeros_like(rewards).to(device)
            lastgaelam = 0
            for t in reversed(range(args.num_steps)):
                if t == args.num_steps - 1:
                    nextnonterminal = 1.0 - next_done
                    nextvalues = next_value
                else:
                    nextnonterminal = 1.0 - dones[t + 1]
                    nextvalues = values[t + 1]
                delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
                advantages[t] = lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
            returns = advantages + values

        # flatten the batch
        b_obs = obs.reshape((-1, obs_dim))
        b_logprobs = logprobs.reshape(-1)
        b_actions = actions.reshape((-1, act_dim))
        b_advantages = advantages.reshape(-1)
        b_returns = returns.reshape(-1)
        b_values = values.reshape(-1)

        # optimizing the policy and value network
        b_inds = np.arange(batch_size)
        clipfracs = []
        for _epoch in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for start in range(0, batch_size, minibatch_size):
                mb_inds = b_inds[start : start + minibatch_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb_inds], b_actions[mb_inds])
                logratio = newlogprob - b_logprobs[mb_inds]
                ratio = logratio.exp()

                with torch.no_grad():
                    old_approx_kl = (-logratio).mean()
                    approx_kl = ((ratio - 1) - logratio).mean()
                    clipfracs += [((ratio - 1.0).abs() > args.clip_coef).float().mean().item()]

                mb_advantages = b_advantages[mb_inds]
                if args.norm_adv:
                    mb_advantages = (mb_advantages - mb_advantages.mean()) / (mb_advantages.std() + 1e-8)

                # policy loss
                pg_loss1 = -mb_advantages * ratio
                pg_loss2 = -mb_advantages * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
                pg_loss = torch.max(pg_loss1, pg_loss2).mean()

                # value loss
                newvalue = newvalue.view(-1)
                if args.clip_vloss:
                    v_loss_unclipped = (newvalue - b_returns[mb_inds]) ** 2
                    v_clipped = b_values[mb_inds] + torch.clamp(
                        newvalue - b_values[mb_inds], -args.clip_coef, args.clip_coef
                    )
                    v_loss_clipped = (v_clipped - b_returns[mb_inds]) ** 2
                    v_loss = 0.5 * torch.max(v_loss_unclipped, v_loss_clipped).mean()
                else:
                    v_loss = 0.5 * ((newvalue - b_returns[mb_inds]) ** 2).mean()

                entropy_loss = entropy.mean()
                loss = pg_loss - args.ent_coef * entropy_loss + v_loss * args.vf_coef

                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

            if args.target_kl and approx_kl > args.target_kl:
                break

        y_pred, y_true = b_values.cpu().numpy(), b_returns.cpu().numpy()
        var_y = np.var(y_true)
        explained_var = np.nan if var_y == 0 else 1 - np.var(y_true - y_pred) / var_y

        writer.add_scalar("charts/learning_rate", optimizer.param_groups[0]["lr"], global_step)
        writer.add_scalar("losses/value_loss", v_loss.item(), global_step)
        writer.add_scalar("losses/policy_loss", pg_loss.item(), global_step)
        writer.add_scalar("losses/entropy", entropy_loss.item(), global_step)
        writer.add_scalar("losses/old_approx_kl", old_approx_kl.item(), global_step)
        writer.add_scalar("losses/approx_kl", approx_kl.item(), global_step)
        writer.add_scalar("losses/clipfrac", np.mean(clipfracs), global_step)
        writer.add_scalar("losses/explained_variance", explained_var, global_step)
        sps = int(global_step / (time.time() - start_time))
        print(f"iteration {iteration}/{num_iterations}: {global_step} steps, SPS {sps}")
        writer.add_scalar("charts/SPS", sps, global_step)

    save_agent(save_path, agent, normalize, args)
    print(f"agent saved to {save_path}; judge it: {AGENT_ENV_VAR}={save_path} brake eval --policy {__file__}:policy")
    envs.close()
    writer.close()
    if args.track:
        wandb.finish()
    return save_path


class CleanRLPolicy:
    """The trained actor as a ``brake eval`` policy: the mean action on normalized observations
    (stateless, so ``brake eval`` runs every landing in one batch)."""

    action_mode = "direct"
    env = "v1"

    def __init__(self, path: str | os.PathLike):
        blob = torch.load(path, map_location="cpu", weights_only=False)
        self.obs_dim = int(blob["obs_dim"])
        if blob.get("env_id", "brake_env/AircraftBrake-v1") != "brake_env/AircraftBrake-v1":
            self.env = "v0"
        self.actor = Agent(self.obs_dim, 1).actor_mean
        self.actor.load_state_dict(blob["actor_mean"])
        self.actor.eval()
        self.normalize = ObsNormalizer((self.obs_dim,), blob["obs_mean"], blob["obs_var"])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(f"the agent observes {self.obs_dim} numbers, the env gives {obs.shape[-1]}")
        x = self.normalize(obs)  # (the training's statistics, frozen)
        with torch.no_grad():
            return np.clip(self.actor(torch.from_numpy(x)).numpy(), -1.0, 1.0)


def policy() -> CleanRLPolicy:
    """``brake eval --policy examples/cleanrl_ppo.py:policy``: the agent at ``$BRAKE_CLEANRL_AGENT``."""
    path = os.environ.get(AGENT_ENV_VAR, DEFAULT_AGENT)
    if not Path(path).is_file():
        raise FileNotFoundError(f"no agent at {path}: train one first, or set {AGENT_ENV_VAR}")
    return CleanRLPolicy(path)


if __name__ == "__main__":
    _args = parse_args()
    from brake_env.cli import exit_unless_extra

    exit_unless_extra("tensorboard", "examples/cleanrl_ppo.py")  # (its SummaryWriter: the [train] extra)
    if _args.track:
        exit_unless_extra("wandb", "examples/cleanrl_ppo.py --track")
    train(_args)
