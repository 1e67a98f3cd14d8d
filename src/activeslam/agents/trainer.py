"""A2C trainer for the Bayesian and deterministic agents.

The run is organised in thesis epochs: every epoch resets all robots (seeded by
``(seed, epoch)``) and steps each of them ``epoch_steps`` times; a collision
ends a Gymnasium episode (the vector env autoresets the robot) while the
epoch goes on, as in the thesis code. Rollouts of ``n_steps`` steps per robot
(the thesis's batch of 16) give n-step returns (:mod:`rollout`); actions are
*sampled* from the actor's mean probabilities during training (greedy at
evaluation). Checkpoints are written at epoch boundaries, where the env state is
a function of the seed alone, so ``resume`` reproduces an uninterrupted run
exactly.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from activeslam.agents.checkpoint import load_checkpoint, load_state_checked, save_checkpoint
from activeslam.agents.config import TrainConfig
from activeslam.agents.logger import RunLogger
from activeslam.agents.networks import build_critic
from activeslam.agents.objectives import actor_loss, value_loss
from activeslam.agents.policy import Actor
from activeslam.agents.rollout import RolloutBuffer
from activeslam.config import from_dict, save_yaml, to_dict
from activeslam.errors import CheckpointError, ConfigError
from activeslam.vdp import Gaussian, mean_only

__all__ = ["A2CTrainer", "train", "epoch_seed", "load_actor"]

CHECKPOINT_DIR = "checkpoint"


def epoch_seed(seed: int, epoch: int) -> int:
    """The env reset seed of ``epoch`` (robots get ``epoch_seed + i``)."""
    return int(np.random.SeedSequence([seed, epoch]).generate_state(1)[0] % (2**31 - 1))


def _flatten_optimizer(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    sd = opt.state_dict()
    tensors, scalars = {}, {}
    for pid, st in sd["state"].items():
        for k, v in st.items():
            if torch.is_tensor(v):
                tensors[f"{pid}.{k}"] = v
            else:
                scalars[f"{pid}.{k}"] = v
    return tensors, {"param_groups": sd["param_groups"], "scalars": scalars}


# A resumed run may extend the budget or change how it reports or computes (threads,
# memory layout: float rounding only); nothing else. Dotted names reach into sections.
RESUME_FREE = ("steps", "progress", "tensorboard", "threads", "a2c.channels_last")


def _resume_relevant(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` (a ``to_dict`` of a TrainConfig) without the ``RESUME_FREE`` keys."""
    out = dict(config)
    for name in RESUME_FREE:
        section, _, key = name.rpartition(".")
        if section:
            out[section] = {k: v for k, v in out[section].items() if k != key}
        else:
            out.pop(name, None)
    return out


def _unflatten_optimizer(opt: torch.optim.Optimizer, tensors: dict, meta: dict) -> None:
    state: dict[int, dict[str, Any]] = {}
    for key, v in tensors.items():
        pid, _, k = key.partition(".")
        state.setdefault(int(pid), {})[k] = v
    for key, v in meta["scalars"].items():
        pid, _, k = key.partition(".")
        state.setdefault(int(pid), {})[k] = v
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})
    for p, st in opt.state.items():  # stored NCHW: lay the state out like its parameter
        for k, v in st.items():
            if torch.is_tensor(v) and v.shape == p.shape and v.stride() != p.stride():
                st[k] = torch.empty_like(p).copy_(v)


@dataclass
class _EpochStats:
    returns: np.ndarray
    collisions: np.ndarray
    variance_sum: float = 0.0
    variance_n: int = 0
    frames: int = 0
    d_opt_sum: float = 0.0
    coverage: np.ndarray | None = None
    episode_returns: list | None = None
    episode_lengths: list | None = None


class A2CTrainer:
    """Trains one agent; see the module docstring.

    Args:
        config: the run configuration.
        out: the run directory (config, logs, checkpoints, metrics.json).
        resume: continue from ``out/checkpoint`` when it exists.
        env_factory: ``callable(num_envs, **env_kwargs) -> VectorEnv`` (default
            :class:`activeslam.envs.ActiveSLAMVectorEnv`).
    """

    def __init__(
        self, config: TrainConfig, out: str | Path, *, resume: bool = False, env_factory=None
    ):
        self.config = config
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.actor = Actor(config.agent, config.network)
        self.critic = build_critic(config.network)
        a2c = config.a2c
        if a2c.channels_last:  # before the optimisers: their state follows the parameters
            self.actor.to(memory_format=torch.channels_last)
            self.critic.to(memory_format=torch.channels_last)
        if a2c.optimizer == "thesis":
            self.actor_opt = torch.optim.SGD(self.actor.parameters(), lr=a2c.actor_lr)
        else:
            self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=a2c.adam_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=a2c.critic_lr)
        self.generator = torch.Generator().manual_seed(config.seed + 1)
        self.steps_done = 0
        self.updates_done = 0
        self.epoch = 0
        if env_factory is None:
            from activeslam.envs import ActiveSLAMVectorEnv

            env_factory = ActiveSLAMVectorEnv
        env_kwargs = dict(config.env)
        env_kwargs.setdefault("world", config.world)
        env_kwargs.setdefault("max_episode_steps", config.epoch_steps)
        self.env = env_factory(a2c.n_envs, **env_kwargs)
        resume_step = None
        if resume and (self.out / CHECKPOINT_DIR / "meta.json").exists():
            self._restore(self.out / CHECKPOINT_DIR)
            resume_step = self.steps_done
        elif resume:
            resume = False
        self.resumed = resume
        save_yaml(config, self.out / "config.yaml")
        self.logger = RunLogger(self.out, tensorboard=config.tensorboard, resume_step=resume_step)
        self.total_updates = self._count_updates()

    # ---------------------------------------------------------------- helpers
    def _count_updates(self) -> int:
        cfg = self.config
        n = 0
        for epoch in range(cfg.n_epochs):
            steps = self._epoch_length(epoch)
            n += -(-steps // cfg.a2c.n_steps)
        return max(n, 1)

    def _epoch_length(self, epoch: int) -> int:
        """Steps per robot in ``epoch`` (the last epoch may be shorter to meet ``steps``)."""
        cfg = self.config
        left = cfg.steps - epoch * cfg.steps_per_epoch
        return max(0, min(cfg.epoch_steps, -(-left // cfg.a2c.n_envs)))

    def _actor_lr(self) -> float:
        a2c = self.config.a2c
        if a2c.optimizer != "thesis":
            return a2c.adam_lr
        frac = min(1.0, self.updates_done / max(1, self.total_updates - 1))
        return a2c.actor_lr + (a2c.actor_lr_end - a2c.actor_lr) * frac  # polynomial, power 1

    def _obs_tensor(self, obs) -> torch.Tensor:
        if isinstance(obs, dict):
            obs = obs["depth"]
        return torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))

    # --------------------------------------------------------------- training
    def train(self) -> dict[str, Any]:
        """Run (or finish) training; returns the final metrics (also in ``metrics.json``)."""
        cfg = self.config
        t_start = time.perf_counter()
        steps_at_start = self.steps_done
        progress = None
        if cfg.progress:
            from tqdm.auto import tqdm

            progress = tqdm(
                total=cfg.steps,
                initial=self.steps_done,
                unit="step",
                desc=f"train {cfg.agent}",
                dynamic_ncols=True,
            )
        last_epoch_row: dict[str, Any] = {}
        try:
            while self.epoch < cfg.n_epochs:
                row = self._run_epoch(self.epoch, progress, t_start, steps_at_start)
                last_epoch_row = row
                self.epoch += 1
                if self.epoch % cfg.checkpoint_every_epochs == 0 or self.epoch == cfg.n_epochs:
                    self.save(self.out / CHECKPOINT_DIR)
        finally:
            if progress is not None:
                progress.close()
            self.logger.close()
        wall = time.perf_counter() - t_start
        metrics = self._final_metrics(last_epoch_row, wall, steps_at_start)
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2))
        return metrics

    def _run_epoch(
        self, epoch: int, progress, t_start: float, steps_at_start: int
    ) -> dict[str, Any]:
        cfg, a2c = self.config, self.config.a2c
        n = a2c.n_envs
        length = self._epoch_length(epoch)
        obs, _ = self.env.reset(seed=epoch_seed(cfg.seed, epoch))
        obs_t = self._obs_tensor(obs)
        valid = np.ones(n, bool)  # False: the next step is an autoreset step
        stats = _EpochStats(
            np.zeros(n),
            np.zeros(n, int),
            coverage=np.zeros(n),
            episode_returns=[],
            episode_lengths=[],
        )
        ep_ret, ep_len = np.zeros(n), np.zeros(n, int)
        buffer = RolloutBuffer(a2c.n_steps, n)
        t = 0
        while t < length:
            horizon = min(a2c.n_steps, length - t)
            buffer.reset()
            obs_list, next_obs_list, preds = [], [], []
            keep_graph = a2c.rollout_graph and n >= 2
            self.actor.train(keep_graph)
            for k in range(horizon):
                # keep_graph acts on the full forward; DET has no variance to skip
                with_var = keep_graph or not self.actor.bayesian or k % a2c.variance_every == 0
                if keep_graph:
                    pred = self.actor(obs_t)
                    preds.append(pred)
                    choice = self.actor.choose(
                        pred, "sample", self.generator, a2c.variance_threshold
                    )
                else:
                    with mean_only(not with_var):  # same mu, no Sigma
                        choice = self.actor.act(
                            obs_t, "sample", self.generator, a2c.variance_threshold
                        )
                actions = choice.actions.numpy()
                next_obs, rewards, term, trunc, info = self.env.step(actions)
                next_t = self._obs_tensor(next_obs)
                buffer.add(actions, rewards, term, trunc, valid)
                obs_list.append(obs_t)
                next_obs_list.append(next_t)
                # epoch statistics (autoreset steps have reward 0 and are skipped)
                stats.returns += np.where(valid, rewards, 0.0)
                stats.collisions += (term & valid).astype(int)
                if with_var:
                    stats.variance_sum += float(choice.variance[torch.from_numpy(valid)].sum())
                    stats.variance_n += int(valid.sum())
                stats.frames += int(valid.sum())
                if "d_opt" in info:
                    stats.d_opt_sum += float(np.sum(np.where(valid, info["d_opt"], 0.0)))
                if "coverage" in info:
                    stats.coverage = np.maximum(stats.coverage, np.asarray(info["coverage"], float))
                ep_ret += np.where(valid, rewards, 0.0)
                ep_len += valid
                done = (term | trunc) & valid
                for i in np.nonzero(done)[0]:
                    stats.episode_returns.append(float(ep_ret[i]))
                    stats.episode_lengths.append(int(ep_len[i]))
                ep_ret[done], ep_len[done] = 0.0, 0
                valid = ~(term | trunc)
                obs_t = next_t
            t += horizon
            self.steps_done += horizon * n
            update_row = self._update(buffer, obs_list, next_obs_list, preds)
            if progress is not None:
                progress.update(horizon * n)
                progress.set_postfix(
                    ret=f"{stats.returns.mean():.0f}",
                    var=f"{stats.variance_sum / max(1, stats.variance_n):.3g}",
                    refresh=False,
                )
            elapsed = time.perf_counter() - t_start
            update_row["time/steps_per_s"] = (self.steps_done - steps_at_start) / max(elapsed, 1e-9)
            self.logger.log(self.steps_done, update_row)
        # open episodes at the epoch end count too (the thesis's epoch return is over 1500 steps)
        row = {
            "epoch": epoch,
            "epoch/return_mean": float(stats.returns.mean()),
            "epoch/return_max": float(stats.returns.max()),
            "epoch/return_min": float(stats.returns.min()),
            "epoch/collisions": float(stats.collisions.mean()),
            "epoch/coverage": float(stats.coverage.mean()),
            "epoch/d_opt": stats.d_opt_sum / max(1, stats.frames),
            "epoch/action_variance": stats.variance_sum / max(1, stats.variance_n),
            "episode/return_mean": float(np.mean(stats.episode_returns))
            if stats.episode_returns
            else None,
            "episode/length_mean": float(np.mean(stats.episode_lengths))
            if stats.episode_lengths
            else None,
            "episode/count": len(stats.episode_returns),
            "time/seconds": time.perf_counter() - t_start,
        }
        self.logger.log(self.steps_done, row, epoch_row=True)
        return row

    def _update(self, buffer: RolloutBuffer, obs_list, next_obs_list, preds) -> dict[str, float]:
        a2c = self.config.a2c
        T, n = buffer.t, buffer.n_envs
        obs = torch.cat(obs_list)  # (T*N, 1, 32, 32), step-major
        with torch.no_grad():
            self.critic.eval()
            # bootstrap values: needed at truncations and at the rollout's last step
            need = buffer.truncated[:T].copy()
            need[T - 1] = True
            bootstrap = np.zeros((T, n))
            idx = np.argwhere(need)
            if len(idx):
                nxt = torch.stack([next_obs_list[tt][i] for tt, i in idx])
                bootstrap[idx[:, 0], idx[:, 1]] = self.critic(nxt).double().numpy()
        returns = torch.from_numpy(buffer.returns(bootstrap, a2c.gamma)).float().reshape(-1)
        mask = torch.from_numpy(buffer.valid[:T]).float().reshape(-1)
        actions = torch.from_numpy(buffer.actions[:T]).reshape(-1)
        self.actor.train()
        self.critic.train()
        values = self.critic(obs)
        advantages = (returns - values).detach()
        if a2c.normalize_advantages and mask.sum() > 1:
            m = mask.bool()
            advantages = (advantages - advantages[m].mean()) / (advantages[m].std() + 1e-8)
        if preds:  # the rollout's own forward passes (see A2CConfig.rollout_graph)
            pred = Gaussian(
                torch.cat([p.mean for p in preds]),
                None if preds[0].var is None else torch.cat([p.var for p in preds]),
                None if preds[0].cov is None else torch.cat([p.cov for p in preds]),
            )
        else:
            pred = self.actor(obs)
        aloss = actor_loss(
            self.actor, pred, actions, advantages, mask,
            objective=a2c.objective, kl_weight=a2c.kl_weight,
            entropy_coef=a2c.entropy_coef, nll_eps=a2c.nll_eps,
        )  # fmt: skip
        closs = value_loss(values, returns, mask)
        critic_total = a2c.value_coef * closs
        if hasattr(self.critic, "kl"):
            critic_total = critic_total + a2c.kl_weight * self.critic.kl()
        lr = self._actor_lr()
        for g in self.actor_opt.param_groups:
            g["lr"] = lr
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        if aloss.variance_loss is None:
            (aloss.loss + critic_total).backward()
            grad_actor = nn.utils.clip_grad_norm_(self.actor.parameters(), a2c.max_grad_norm)
        else:  # objective "split": the NLL reaches the weight variances only
            var_params = self.actor.variance_parameters()
            var_grads = torch.autograd.grad(aloss.variance_loss, var_params, retain_graph=True)
            (aloss.loss + critic_total).backward()
            for p, g in zip(var_params, var_grads, strict=True):
                p.grad = g if p.grad is None else p.grad + g
            grad_actor = nn.utils.clip_grad_norm_(self.actor.mean_parameters(), a2c.max_grad_norm)
            nn.utils.clip_grad_norm_(var_params, a2c.max_grad_norm)
        grad_critic = nn.utils.clip_grad_norm_(self.critic.parameters(), a2c.max_grad_norm)
        self.actor_opt.step()
        self.critic_opt.step()
        self.updates_done += 1
        valid = mask.bool()
        return {
            "train/actor_loss": float(aloss.loss.detach()),
            "train/policy_loss": aloss.policy,
            "train/nll": aloss.nll,
            "train/kl": aloss.kl,
            "train/entropy": aloss.entropy,
            "train/value_loss": float(closs.detach()),
            "train/actor_lr": lr,
            "train/grad_norm_actor": float(grad_actor),
            "train/grad_norm_critic": float(grad_critic),
            "rollout/reward_mean": float(
                torch.from_numpy(buffer.rewards[:T]).reshape(-1)[valid].mean()
            )
            if valid.any()
            else 0.0,
            "rollout/value_mean": float(values.detach()[valid].mean()) if valid.any() else 0.0,
            "rollout/advantage_mean": float(advantages[valid].mean()) if valid.any() else 0.0,
        }

    # ----------------------------------------------------------- checkpoints
    def save(self, directory: str | Path) -> Path:
        """Write a checkpoint (weights, optimisers, RNG states, counters)."""
        a_t, a_meta = _flatten_optimizer(self.actor_opt)
        c_t, c_meta = _flatten_optimizer(self.critic_opt)
        parts = {
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_opt": a_t,
            "critic_opt": c_t,
            "rng": {"torch": torch.get_rng_state(), "sampler": self.generator.get_state()},
        }
        meta = {
            "kind": "activeslam-a2c",
            "agent": self.config.agent,
            "config": to_dict(self.config),
            "step": self.steps_done,
            "updates": self.updates_done,
            "epoch": self.epoch,
            "actor_opt": a_meta,
            "critic_opt": c_meta,
        }
        return save_checkpoint(directory, parts, meta)

    def _restore(self, directory: Path) -> None:
        parts, meta = load_checkpoint(directory)
        saved = from_dict(TrainConfig, meta["config"], where=f"{directory}/meta.json:config")
        old, new = _resume_relevant(to_dict(saved)), _resume_relevant(to_dict(self.config))
        if old != new:
            diff = [k for k, v in old.items() if new.get(k) != v]
            raise ConfigError(
                f"{directory}: cannot resume: the run's config differs from the checkpoint's in {diff}"
            )
        load_state_checked(self.actor, parts["actor"], f"{directory} (actor)")
        load_state_checked(self.critic, parts["critic"], f"{directory} (critic)")
        _unflatten_optimizer(self.actor_opt, parts.get("actor_opt", {}), meta["actor_opt"])
        _unflatten_optimizer(self.critic_opt, parts.get("critic_opt", {}), meta["critic_opt"])
        torch.set_rng_state(parts["rng"]["torch"])
        self.generator.set_state(parts["rng"]["sampler"])
        self.steps_done, self.updates_done, self.epoch = (
            meta["step"],
            meta["updates"],
            meta["epoch"],
        )

    def _final_metrics(
        self, last: dict[str, Any], wall: float, steps_at_start: int
    ) -> dict[str, Any]:
        rows = [r for r in self.logger.rows() if "epoch" in r]
        curve = [(r["step"], r["epoch/return_mean"]) for r in rows]
        return {
            "agent": self.config.agent,
            "world": self.config.world,
            "seed": self.config.seed,
            "steps": self.steps_done,
            "updates": self.updates_done,
            "epochs": self.epoch,
            "wall_seconds_this_session": wall,
            "steps_per_s_this_session": (self.steps_done - steps_at_start) / max(wall, 1e-9),
            "final_epoch": last,
            "learning_curve": curve,
            "checkpoint": str(self.out / CHECKPOINT_DIR),
        }


def train(config: TrainConfig, out: str | Path, *, resume: bool = False, env_factory=None) -> dict:
    """Train an agent into ``out``; see :class:`A2CTrainer`."""
    return A2CTrainer(config, out, resume=resume, env_factory=env_factory).train()


def load_actor(checkpoint: str | Path) -> Actor:
    """The actor of a training checkpoint, in eval mode."""
    parts, meta = load_checkpoint(checkpoint)
    if meta.get("kind") != "activeslam-a2c" or "actor" not in parts:
        raise CheckpointError(f"{checkpoint}: not an activeslam A2C checkpoint")
    cfg = from_dict(TrainConfig, meta["config"], where=f"{checkpoint}/meta.json:config")
    actor = Actor(cfg.agent, cfg.network)
    load_state_checked(actor, parts["actor"], f"{checkpoint} (actor)")
    actor.eval()
    return actor
