"""A2C trainer for the Bayesian and deterministic agents.

The run is organised in thesis epochs: every epoch resets all robots (seeded by
``(seed, epoch)``) and steps each of them ``epoch_steps`` times; a collision
ends a Gymnasium episode (the vector env autoresets the robot) while the
epoch goes on, as in the thesis code. Rollouts of ``n_steps`` steps per robot
(the thesis's batch of 16) give n-step returns (:mod:`rollout`); actions are
*sampled* from the actor's mean probabilities during training (greedy at
evaluation). Checkpoints are written at epoch boundaries, where the env state is
a function of the seed alone, so ``resume`` reproduces an uninterrupted run
exactly. With ``worlds`` set, each epoch first moves all robots to the world of that
epoch (:mod:`activeslam.agents.world_schedule`, drawn from ``(seed, epoch)``).

No run is lost or silently changed: training into a directory that already holds a
run needs ``resume`` (continue it) or ``force`` (start it anew, removing its files);
``resume`` needs a checkpoint there; resuming a finished run changes no file and
returns its ``metrics.json`` with a :class:`RunFinishedWarning` (exit 0 in the CLI).
A NaN or infinite loss, gradient norm or tensor stops the run with a
:class:`TrainingDivergedError` naming the step and the value; the last checkpoint,
written before, is kept (a non-finite one is never written).
"""

from __future__ import annotations

import errno
import json
import math
import shutil
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from gymnasium.wrappers.vector import RecordEpisodeStatistics
from torch import nn

from activeslam.agents.actor import Actor
from activeslam.agents.checkpoint import (
    load_checkpoint,
    load_state_checked,
    non_finite,
    save_checkpoint,
)
from activeslam.agents.config import TrainConfig
from activeslam.agents.logger import RunLogger, read_rows
from activeslam.agents.networks import build_critic
from activeslam.agents.objectives import actor_loss, value_loss
from activeslam.agents.policy import ActorPolicy, as_observation_tensor
from activeslam.agents.rollout import RolloutBuffer
from activeslam.agents.world_schedule import WorldSchedule, check_heldout, suite_env
from activeslam.config import from_dict, to_dict
from activeslam.errors import ActiveSLAMError, CheckpointError, ConfigError, ResultError
from activeslam.rollout import EpochStats, Rollout
from activeslam.seeding import derive_seed
from activeslam.vdp import Gaussian

__all__ = [
    "A2CTrainer",
    "same_run",
    "train",
    "epoch_seed",
    "load_actor",
    "TrainingDivergedError",
    "RunFinishedWarning",
]

CHECKPOINT_DIR = "checkpoint"
METRICS_FILE = "metrics.json"
RUN_FILES = (CHECKPOINT_DIR, METRICS_FILE, "log.jsonl", "epochs.csv", "config.yaml", "tb")
"""What a training run writes in its directory (``force`` removes exactly these)."""
_DISK_FULL = (errno.ENOSPC, errno.EDQUOT)
_META_KEYS = ("config", "step", "updates", "epoch", "actor_opt", "critic_opt")


class TrainingDivergedError(ActiveSLAMError):
    """A loss, gradient norm or network tensor became NaN or infinite while training."""


class RunFinishedWarning(UserWarning):
    """``resume`` of a run that has already reached its ``steps``: nothing to do."""


def _check_out(out: Path, resume: bool, force: bool) -> None:
    """Refuse to overwrite a run silently, or to resume one that has no checkpoint."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a directory")
    if resume and force:
        raise ConfigError(
            f"{out}: --resume and --force exclude each other "
            "(--resume continues the run, --force starts it anew)"
        )
    found = [name for name in RUN_FILES if (out / name).exists()]
    if resume and not (out / CHECKPOINT_DIR / "meta.json").exists():
        hint = "start it anew with --force" if found else "train without --resume to start it"
        raise CheckpointError(
            f"{out}: nothing to resume: no checkpoint in {out / CHECKPOINT_DIR} ({hint})"
        )
    if found and not resume and not force:
        raise ConfigError(
            f"{out}: already holds a training run ({', '.join(found)}); continue it with "
            "--resume or start it anew (deleting it) with --force"
        )


def _remove_run_files(out: Path) -> None:
    for name in RUN_FILES:
        path = out / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write ``data`` to ``path`` atomically (a temporary, then a rename)."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2))
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    tmp.replace(path)


def _read_metrics(path: Path) -> dict[str, Any]:
    try:
        metrics = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ResultError(
            f"{path}: unreadable ({exc}); delete it and resume the run to write it again"
        ) from None
    if not isinstance(metrics, dict):
        raise ResultError(f"{path}: not a metrics object (a JSON {type(metrics).__name__})")
    return metrics


def epoch_seed(seed: int, epoch: int) -> int:
    """The env reset seed of ``epoch`` (robots get ``epoch_seed + i``)."""
    return derive_seed(seed, epoch)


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


def _config_dict(config: TrainConfig) -> dict[str, Any]:
    """``to_dict(config)`` as runs store it: without ``worlds`` when it is None, so a run
    on one world writes the config it wrote before ``worlds`` existed."""
    out = to_dict(config)
    if out.get("worlds") is None:
        out.pop("worlds", None)
    return out


def _save_config(config: TrainConfig, path: Path) -> None:
    """Write ``config.yaml`` (atomically, as :func:`activeslam.config.save_yaml`)."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(yaml.safe_dump(_config_dict(config), sort_keys=False))
    tmp.replace(path)


def same_run(saved_config: dict[str, Any], config: TrainConfig) -> bool:
    """Whether a stored run's config (``meta.json``'s ``config``) trains the same network
    as ``config``, up to the ``RESUME_FREE`` keys (budget, reporting, threads)."""
    saved = to_dict(from_dict(TrainConfig, saved_config, where="config"))
    return _resume_relevant(saved) == _resume_relevant(to_dict(config))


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
class _Batch:
    """One rollout of T steps of N robots, as the update needs it."""

    buffer: RolloutBuffer
    obs: list[torch.Tensor]
    next_obs: list[torch.Tensor]
    preds: list[Gaussian]
    """The rollout's own forward passes (``a2c.rollout_graph``), else empty."""


class A2CTrainer:
    """Trains one agent; see the module docstring.

    Args:
        config: the run configuration.
        out: the run directory (config, logs, checkpoints, metrics.json).
        resume: continue the run from ``out/checkpoint`` (which must exist). A run that
            has already reached ``config.steps`` is left as it is (``train`` returns its
            metrics with a :class:`RunFinishedWarning`).
        force: start anew in a directory that already holds a run, removing its files
            (``RUN_FILES``). Without ``resume`` or ``force`` such a directory is refused.
        env_factory: ``callable(num_envs, **env_kwargs) -> VectorEnv`` (default
            :class:`activeslam.envs.ActiveSLAMVectorEnv`).

    Raises:
        ConfigError: ``out`` holds a run and neither ``resume`` nor ``force`` is set,
            or the checkpoint's config differs from ``config``.
        CheckpointError: ``resume`` without a (valid) checkpoint.
    """

    def __init__(
        self,
        config: TrainConfig,
        out: str | Path,
        *,
        resume: bool = False,
        force: bool = False,
        env_factory=None,
    ):
        self.config = config
        self.out = Path(out)
        _check_out(self.out, resume, force)
        self.out.mkdir(parents=True, exist_ok=True)
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.actor = Actor(config.agent, config.network)
        self.critic = build_critic(config.network)
        self._make_optimizers()
        self.generator = torch.Generator().manual_seed(config.seed + 1)
        self.policy = ActorPolicy(self.actor, "sample", generator=self.generator,
                                  threshold=config.a2c.variance_threshold, signals=("variance",))  # fmt: skip
        self.steps_done = 0
        self.updates_done = 0
        self.epoch = 0
        self.schedule = None if config.worlds is None else WorldSchedule(config.worlds, config.seed)
        self.env = self._make_env(env_factory)
        self.rollout = Rollout(self.env, self.policy)
        self.resumed = resume
        self.saved_step: int | None = None
        """The step of the last checkpoint in ``out`` (None: none yet)."""
        if resume:
            self._restore(self.out / CHECKPOINT_DIR)
            self.saved_step = self.steps_done
        elif force:
            _remove_run_files(self.out)
        self.finished = self.steps_done >= config.steps
        """A resumed run that has already reached ``config.steps``: ``train`` changes nothing."""
        self.logger = None
        if not self.finished:
            if config.worlds is not None:
                check_heldout(config.worlds)
            _save_config(config, self.out / "config.yaml")
            self.logger = RunLogger(self.out, tensorboard=config.tensorboard,
                                    resume_step=self.saved_step)  # fmt: skip
        self.total_updates = self._count_updates()

    def _make_optimizers(self) -> None:
        a2c = self.config.a2c
        if a2c.channels_last:  # before the optimisers: their state follows the parameters
            self.actor.to(memory_format=torch.channels_last)
            self.critic.to(memory_format=torch.channels_last)
        if a2c.optimizer == "thesis":
            self.actor_opt = torch.optim.SGD(self.actor.parameters(), lr=a2c.actor_lr)
        else:
            self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=a2c.adam_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=a2c.critic_lr)

    def _make_env(self, env_factory):
        cfg = self.config
        if env_factory is None:
            from activeslam.envs import ActiveSLAMVectorEnv

            env_factory = ActiveSLAMVectorEnv
        env_kwargs = dict(cfg.env)
        if self.schedule is not None:  # epoch 0's world; each epoch sets its own
            env_kwargs = suite_env(env_kwargs)
            env_kwargs["world"] = self.schedule.load(self.schedule.spec(0))
        env_kwargs.setdefault("world", cfg.world)
        env_kwargs.setdefault("max_episode_steps", cfg.epoch_steps)
        env = RecordEpisodeStatistics(env_factory(cfg.a2c.n_envs, **env_kwargs))
        if self.schedule is not None and not hasattr(env.unwrapped, "set_world"):
            name = type(env.unwrapped).__name__
            raise ConfigError(f"worlds: the env {name} cannot switch worlds (no set_world)")
        return env

    def _set_epoch_world(self, epoch: int) -> str | None:
        """With ``worlds``: move the robots to ``epoch``'s world (at the reset); its spec."""
        if self.schedule is None:
            return None
        spec = self.schedule.spec(epoch)
        self.env.unwrapped.set_world(self.schedule.load(spec))
        return spec

    # ---------------------------------------------------------------- helpers
    def _count_updates(self) -> int:
        """Updates of the whole run: those done, plus those of the epochs still to run."""
        cfg = self.config
        n, done = self.updates_done, self.steps_done
        while done < cfg.steps:
            length = self._epoch_length(done)
            n += -(-length // cfg.a2c.n_steps)
            done += length * cfg.a2c.n_envs
        return max(n, 1)

    def _epoch_length(self, steps_done: int) -> int:
        """Steps per robot of the epoch that starts at ``steps_done``: ``epoch_steps``, or
        fewer to meet ``steps``. From the steps done, not the epoch index: a run extended
        past a budget that ended mid-epoch goes on with full epochs."""
        cfg = self.config
        left = cfg.steps - steps_done
        return max(0, min(cfg.epoch_steps, -(-left // cfg.a2c.n_envs)))

    def _actor_lr(self) -> float:
        a2c = self.config.a2c
        if a2c.optimizer != "thesis":
            return a2c.adam_lr
        frac = min(1.0, self.updates_done / max(1, self.total_updates - 1))
        return a2c.actor_lr + (a2c.actor_lr_end - a2c.actor_lr) * frac  # polynomial, power 1

    # --------------------------------------------------------------- training
    def train(self) -> dict[str, Any]:
        """Run (or finish) training; returns the final metrics (also in ``metrics.json``).

        Raises:
            TrainingDivergedError: a NaN or infinite loss, gradient norm or tensor.
            CheckpointError: the disk filled up (the last checkpoint is kept).
        """
        if self.finished:
            return self._finished_metrics()
        cfg = self.config
        clock = (time.perf_counter(), self.steps_done)
        progress = None
        if cfg.progress:
            from tqdm.auto import tqdm

            progress = tqdm(total=cfg.steps, initial=self.steps_done, unit="step",
                            desc=f"train {cfg.agent}", dynamic_ncols=True)  # fmt: skip
        last_epoch_row: dict[str, Any] = {}
        try:
            while self.steps_done < cfg.steps:
                last_epoch_row = self._run_epoch(self.epoch, progress, clock)
                self.epoch += 1
                done = self.steps_done >= cfg.steps
                if self.epoch % cfg.checkpoint_every_epochs == 0 or done:
                    self.save(self.out / CHECKPOINT_DIR)
            wall = time.perf_counter() - clock[0]
            metrics = self._final_metrics(last_epoch_row, wall, clock[1])
            _write_json(self.out / METRICS_FILE, metrics)
        except OSError as exc:
            if exc.errno not in _DISK_FULL:
                raise
            raise CheckpointError(
                f"{self.out}: disk full while writing {Path(exc.filename or 'the logs').name}; "
                f"{self._kept()}; free space and continue with --resume"
            ) from None
        finally:
            if progress is not None:
                progress.close()
            self.logger.close()
        return metrics

    def _finished_metrics(self) -> dict[str, Any]:
        """``train`` of a finished run: its metrics, no file changed (see the class)."""
        path, cfg = self.out / METRICS_FILE, self.config
        done = f"the run is already finished ({self.steps_done} steps done, --steps {cfg.steps})"
        if path.exists():
            metrics = _read_metrics(path)
            note = "nothing to do, no file changed (raise --steps to train on)"
        else:  # stopped after its last checkpoint, before metrics.json
            metrics = self._final_metrics({}, 0.0, self.steps_done)
            _write_json(path, metrics)
            note = f"wrote its missing {METRICS_FILE} from the logs"
        warnings.warn(f"{self.out}: {done}; {note}", RunFinishedWarning, stacklevel=3)
        return metrics

    def _kept(self) -> str:
        """Which checkpoint survives a stopped run, for error messages."""
        if self.saved_step is None:
            return "no checkpoint was written yet"
        return f"the last checkpoint (step {self.saved_step}) is kept"

    def _diverged(self, where: str, what: str) -> TrainingDivergedError:
        return TrainingDivergedError(
            f"{self.out}: training diverged at step {self.steps_done} ({where}): {what}; "
            f"stopped, {self._kept()} (a lower learning rate may help)"
        )

    def _check_finite(self, values: dict[str, float]) -> None:
        """TrainingDivergedError at the first NaN or infinite value (floats already at hand).

        Called before the optimiser step, so the weights stay as they were. The critic's
        loss comes first: the advantages come from it, so a non-finite critic makes the
        actor's losses non-finite too."""
        for name, value in values.items():
            if not math.isfinite(value):
                raise self._diverged(f"update {self.updates_done + 1}", f"{name} is {value}")

    def _check_networks(self, when: str) -> None:
        """TrainingDivergedError if an actor or critic tensor holds a NaN or an inf, or if
        the actor's output on the robots' current frames does (finite weights so large
        that the activations overflow). One eval-mode forward of N frames."""
        where = f"after update {self.updates_done}"
        for part, net in (("actor", self.actor), ("critic", self.critic)):
            bad = non_finite(net.state_dict())
            if bad:
                raise self._diverged(where, f"{part}.{bad[0]} holds NaN or inf ({when})")
        mode = self.actor.training
        self.actor.eval()  # no dropout draw, no batch-norm update: no state changes
        with torch.no_grad():
            pred = self.actor(as_observation_tensor(self.rollout.obs))
        self.actor.train(mode)
        outputs = [t for t in (pred.mean, pred.var, pred.cov) if t is not None]
        if not all(bool(torch.isfinite(t).all()) for t in outputs):
            what = f"the actor's output is NaN or inf, its weights overflow ({when})"
            raise self._diverged(where, what)

    def _run_epoch(self, epoch: int, progress, clock: tuple[float, int]) -> dict[str, Any]:
        """One thesis epoch: reset every robot, then rollouts and updates until its end."""
        a2c = self.config.a2c
        length = self._epoch_length(self.steps_done)
        world = self._set_epoch_world(epoch)
        self.rollout.reset(seed=epoch_seed(self.config.seed, epoch))
        stats = EpochStats(a2c.n_envs)
        t = 0
        while t < length:
            horizon = min(a2c.n_steps, length - t)
            try:
                batch = self._collect(horizon, stats)
            except (RuntimeError, ValueError):  # e.g. sampling from NaN probabilities
                self._check_networks("found when the robots acted")
                raise
            t += horizon
            self.steps_done += horizon * a2c.n_envs
            row = self._update(batch)
            if progress is not None:
                progress.update(horizon * a2c.n_envs)
                var = float(stats.variance_sum.sum() / max(1, stats.variance_n.sum()))
                progress.set_postfix(ret=f"{stats.returns.mean():.0f}", var=f"{var:.3g}",
                                     refresh=False)  # fmt: skip
            elapsed = time.perf_counter() - clock[0]
            row["time/steps_per_s"] = (self.steps_done - clock[1]) / max(elapsed, 1e-9)
            self.logger.log(self.steps_done, row)
        row = self._epoch_row(epoch, stats, time.perf_counter() - clock[0])
        if world is not None:
            row = {"epoch": epoch, "world": world, **row}
        self.logger.log(self.steps_done, row, epoch_row=True)
        return row

    def _collect(self, horizon: int, stats: EpochStats) -> _Batch:
        """``horizon`` steps of every robot with sampled actions (see ``A2CConfig``)."""
        a2c = self.config.a2c
        batch = _Batch(RolloutBuffer(a2c.n_steps, a2c.n_envs), [], [], [])
        keep_graph = a2c.rollout_graph and a2c.n_envs >= 2
        self.actor.train(keep_graph)
        for k in range(horizon):
            if keep_graph:  # the full forward, kept for the update
                pred = self.actor(as_observation_tensor(self.rollout.obs))
                batch.preds.append(pred)
                choice = self.policy.choose(pred)
            else:  # DET has no variance to skip
                self.policy.variance = not self.actor.bayesian or k % a2c.variance_every == 0
                choice = self.rollout.act()
            step = self.rollout.step(choice)
            stats.add(step)
            batch.buffer.add(choice.actions, step.reward, step.terminated, step.truncated,
                             step.valid)  # fmt: skip
            batch.obs.append(as_observation_tensor(step.obs))
            batch.next_obs.append(as_observation_tensor(step.next_obs))
        return batch

    @staticmethod
    def _epoch_row(epoch: int, stats: EpochStats, seconds: float) -> dict[str, Any]:
        """The epoch's log row; open episodes at the epoch end count too (the thesis's
        epoch return is over 1500 steps)."""
        episodes = stats.episode_returns
        return {
            "epoch": epoch,
            "epoch/return_mean": float(stats.returns.mean()),
            "epoch/return_max": float(stats.returns.max()),
            "epoch/return_min": float(stats.returns.min()),
            "epoch/collisions": float(stats.collisions.mean()),
            "epoch/coverage": float(stats.coverage.mean()),
            "epoch/d_opt": stats.d_opt_sum / max(1, int(stats.frames.sum())),
            "epoch/action_variance": float(stats.variance_sum.sum())
            / max(1, int(stats.variance_n.sum())),
            "episode/return_mean": float(np.mean(episodes)) if episodes else None,
            "episode/length_mean": float(np.mean(stats.episode_lengths)) if episodes else None,
            "episode/count": len(episodes),
            "time/seconds": seconds,
        }

    def _bootstrap(self, batch: _Batch) -> np.ndarray:
        """(T, N) critic values V(s'_t) where the n-step return needs them: at truncations
        and at the rollout's last step."""
        buffer = batch.buffer
        T, n = buffer.t, buffer.n_envs
        need = buffer.truncated[:T].copy()
        need[T - 1] = True
        bootstrap = np.zeros((T, n))
        idx = np.argwhere(need)
        with torch.no_grad():
            self.critic.eval()
            if len(idx):
                nxt = torch.stack([batch.next_obs[tt][i] for tt, i in idx])
                bootstrap[idx[:, 0], idx[:, 1]] = self.critic(nxt).double().numpy()
        return bootstrap

    def _update(self, batch: _Batch) -> dict[str, float]:
        """One A2C update of actor and critic on ``batch``; returns the log row."""
        a2c, buffer = self.config.a2c, batch.buffer
        T = buffer.t
        obs = torch.cat(batch.obs)  # (T*N, 1, 32, 32), step-major
        returns = torch.from_numpy(buffer.returns(self._bootstrap(batch), a2c.gamma))
        returns = returns.float().reshape(-1)
        mask = torch.from_numpy(buffer.valid[:T]).float().reshape(-1)
        actions = torch.from_numpy(buffer.actions[:T]).reshape(-1)
        self.actor.train()
        self.critic.train()
        values = self.critic(obs)
        advantages = (returns - values).detach()
        if a2c.normalize_advantages and mask.sum() > 1:
            m = mask.bool()
            advantages = (advantages - advantages[m].mean()) / (advantages[m].std() + 1e-8)
        pred = _concat(batch.preds) if batch.preds else self.actor(obs)
        aloss = actor_loss(
            self.actor, pred, actions, advantages, mask,
            objective=a2c.objective, kl_weight=a2c.kl_weight,
            entropy_coef=a2c.entropy_coef, nll_eps=a2c.nll_eps, nll_weight=a2c.nll_weight,
        )  # fmt: skip
        closs = value_loss(values, returns, mask)
        critic_total = a2c.value_coef * closs
        if hasattr(self.critic, "kl"):
            critic_total = critic_total + a2c.kl_weight * self.critic.kl()
        losses = {
            "train/actor_loss": float(aloss.loss.detach()),
            "train/policy_loss": aloss.policy,
            "train/nll": aloss.nll,
            "train/kl": aloss.kl,
            "train/entropy": aloss.entropy,
            "train/value_loss": float(closs.detach()),
        }
        self._check_finite({"train/value_loss": losses["train/value_loss"], **losses})
        lr = self._actor_lr()
        grads = self._step_optimizers(aloss, critic_total, lr)
        self.updates_done += 1
        valid = mask.bool()
        rewards = torch.from_numpy(buffer.rewards[:T]).reshape(-1)
        return {
            **losses,
            "train/actor_lr": lr,
            "train/grad_norm_actor": grads[0],
            "train/grad_norm_critic": grads[1],
            "rollout/reward_mean": _masked_mean(rewards, valid),
            "rollout/value_mean": _masked_mean(values.detach(), valid),
            "rollout/advantage_mean": _masked_mean(advantages, valid),
        }

    def _step_optimizers(self, aloss, critic_total, lr: float) -> tuple[float, float]:
        """Backward, clip and step both optimisers; returns the gradient norms.

        Objective ``split``: the NLL's gradient reaches the weight variances only."""
        max_norm = self.config.a2c.max_grad_norm
        for g in self.actor_opt.param_groups:
            g["lr"] = lr
        self.actor_opt.zero_grad(set_to_none=True)
        self.critic_opt.zero_grad(set_to_none=True)
        norms = {}
        if aloss.variance_loss is None:
            (aloss.loss + critic_total).backward()
            grad_actor = nn.utils.clip_grad_norm_(self.actor.parameters(), max_norm)
        else:
            var_params = self.actor.variance_parameters()
            var_grads = torch.autograd.grad(aloss.variance_loss, var_params, retain_graph=True)
            (aloss.loss + critic_total).backward()
            for p, g in zip(var_params, var_grads, strict=True):
                p.grad = g if p.grad is None else p.grad + g
            grad_actor = nn.utils.clip_grad_norm_(self.actor.mean_parameters(), max_norm)
            norms["the gradient norm of the weight variances"] = float(
                nn.utils.clip_grad_norm_(var_params, max_norm)
            )
        grad_critic = nn.utils.clip_grad_norm_(self.critic.parameters(), max_norm)
        norms["train/grad_norm_actor"] = float(grad_actor)
        norms["train/grad_norm_critic"] = float(grad_critic)
        self._check_finite(norms)  # before the step: the weights stay as they were
        self.actor_opt.step()
        self.critic_opt.step()
        return norms["train/grad_norm_actor"], norms["train/grad_norm_critic"]

    # ----------------------------------------------------------- checkpoints
    def save(self, directory: str | Path) -> Path:
        """Write a checkpoint (weights, optimisers, RNG states, counters).

        Raises:
            TrainingDivergedError: a weight holds a NaN or an inf (nothing is written)."""
        self._check_networks("found before writing the checkpoint")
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
            "config": _config_dict(self.config),
            "step": self.steps_done,
            "updates": self.updates_done,
            "epoch": self.epoch,
            "actor_opt": a_meta,
            "critic_opt": c_meta,
        }
        out = save_checkpoint(directory, parts, meta)
        self.saved_step = self.steps_done
        return out

    def _restore(self, directory: Path) -> None:
        parts, meta = load_checkpoint(directory)
        missing = [k for k in _META_KEYS if k not in meta]
        missing += [f"tensors {k}.*" for k in ("actor", "critic", "rng") if k not in parts]
        if missing:
            raise CheckpointError(
                f"{directory}: not a resumable training checkpoint (it lacks {missing})"
            )
        saved = from_dict(TrainConfig, meta["config"], where=f"{directory}/meta.json:config")
        old, new = _resume_relevant(to_dict(saved)), _resume_relevant(to_dict(self.config))
        if old != new:
            diff = [k for k, v in old.items() if new.get(k) != v]
            raise ConfigError(
                f"{directory}: cannot resume: the run's config differs from the checkpoint's in {diff}"
            )
        load_state_checked(self.actor, parts["actor"], f"{directory} (actor)")
        load_state_checked(self.critic, parts["critic"], f"{directory} (critic)")
        try:
            _unflatten_optimizer(self.actor_opt, parts.get("actor_opt", {}), meta["actor_opt"])
            _unflatten_optimizer(self.critic_opt, parts.get("critic_opt", {}), meta["critic_opt"])
            torch.set_rng_state(parts["rng"]["torch"])
            self.generator.set_state(parts["rng"]["sampler"])
            counters = [int(meta[k]) for k in ("step", "updates", "epoch")]
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CheckpointError(
                f"{directory}: cannot restore its optimiser, RNG or counters "
                f"({type(exc).__name__}: {exc})"
            ) from None
        self.steps_done, self.updates_done, self.epoch = counters

    def _final_metrics(
        self, last: dict[str, Any], wall: float, steps_at_start: int
    ) -> dict[str, Any]:
        rows = [r for r in read_rows(self.out / "log.jsonl") if "epoch" in r]
        curve = [(r["step"], r["epoch/return_mean"]) for r in rows]
        if not last and rows:  # nothing trained this session: the log's last epoch
            last = {k: v for k, v in rows[-1].items() if k != "step"}
        worlds = {} if self.config.worlds is None else {"worlds": self.config.worlds}
        return {
            "agent": self.config.agent,
            "world": self.config.world,
            **worlds,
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


def _concat(preds: list[Gaussian]) -> Gaussian:
    """The rollout's per-step predictions as one batch (step-major, like the observations)."""
    return Gaussian(
        torch.cat([p.mean for p in preds]),
        None if preds[0].var is None else torch.cat([p.var for p in preds]),
        None if preds[0].cov is None else torch.cat([p.cov for p in preds]),
    )


def _masked_mean(x: torch.Tensor, valid: torch.Tensor) -> float:
    return float(x[valid].mean()) if valid.any() else 0.0


def train(
    config: TrainConfig,
    out: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    env_factory=None,
) -> dict:
    """Train an agent into ``out``; see :class:`A2CTrainer` (``resume``, ``force``)."""
    trainer = A2CTrainer(config, out, resume=resume, force=force, env_factory=env_factory)
    return trainer.train()


def load_actor(checkpoint: str | Path) -> Actor:
    """The actor of a training checkpoint, in eval mode.

    Raises:
        CheckpointError: not an A2C checkpoint, corrupt (SHA-256), or non-finite tensors.
    """
    parts, meta = load_checkpoint(checkpoint)
    if meta.get("kind") != "activeslam-a2c" or "actor" not in parts:
        raise CheckpointError(f"{checkpoint}: not an activeslam A2C checkpoint")
    if "config" not in meta:
        raise CheckpointError(f"{checkpoint}/meta.json: no 'config' (the actor's architecture)")
    cfg = from_dict(TrainConfig, meta["config"], where=f"{checkpoint}/meta.json:config")
    actor = Actor(cfg.agent, cfg.network)
    load_state_checked(actor, parts["actor"], f"{checkpoint} (actor)")
    actor.eval()
    return actor
