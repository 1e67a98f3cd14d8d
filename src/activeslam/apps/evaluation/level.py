"""One evaluation level: ``epochs`` robot-epochs of a policy under one perturbation."""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from activeslam.apps.evaluation.config import EvalConfig, eval_seed, level_label
from activeslam.apps.evaluation.protocol import v2_spawns
from activeslam.errors import ConfigError
from activeslam.policy import BASELINES, OVERRIDE_THRESHOLD, make_baseline
from activeslam.results import EpochRecord, Timing, from_json, to_json
from activeslam.rollout import EpochStats, FrameLog, Rollout

__all__ = ["LevelRun", "checkpoint_world", "run_level"]

_NOT_SIGNALS = ("variance", "snr_db")
"""Choice signals kept apart from the warning signals (the variance is kept on its own)."""


@dataclass
class LevelRun:
    """A finished level: per-epoch records, per-frame signals and one recorded epoch."""

    label: str
    noise: str
    level: float
    kind: str
    """``bayes``, ``det`` or ``baseline``."""
    mode: str
    threshold: float | None
    records: list[EpochRecord]
    frame_variance: np.ndarray
    """Sigma[a_hat, a_hat] of every valid frame (epoch order, then step order)."""
    frame_epoch: np.ndarray
    """The epoch of each frame."""
    frame_signals: dict[str, np.ndarray]
    """Warning signals per frame (``entropy``, ``trace``), aligned with ``frame_variance``."""
    trajectory: dict[str, Any]
    """Epoch 0 of robot 0: poses, collision steps, final SLAM map, a clean/seen frame."""
    timing: Timing

    _ARRAYS = ("frame_variance", "frame_epoch", "frame_signals", "trajectory")

    def plain(self) -> dict[str, Any]:
        """The JSON-able part (for the level cache; arrays are stored next to it)."""
        return {f.name: to_json(getattr(self, f.name)) for f in dataclasses.fields(self)
                if f.name not in self._ARRAYS}  # fmt: skip

    @classmethod
    def from_parts(cls, plain: dict[str, Any], arrays: dict[str, Any]) -> LevelRun:
        """Inverse of :meth:`plain` plus the arrays."""
        return cls(
            **{k: v for k, v in plain.items() if k not in ("records", "timing")},
            records=[from_json(EpochRecord, r, "level") for r in plain["records"]],
            timing=from_json(Timing, plain["timing"], "level.timing"),
            **arrays,
        )


def checkpoint_world(checkpoint) -> str:
    """The training world of a checkpoint (circuit2 for a baseline or an in-memory actor)."""
    if isinstance(checkpoint, str | Path) and str(checkpoint) not in BASELINES:
        meta = Path(checkpoint) / "meta.json"
        if meta.exists():
            return json.loads(meta.read_text())["config"].get("world", "circuit2")
    return "circuit2"


def level_policy(checkpoint, cfg: EvalConfig, noise: str, level: float, threshold):
    """(kind, mode, tau, policy) of a level: a baseline, or the actor behind the perturbation."""
    from activeslam.agents import ActorPolicy, load_actor
    from activeslam.agents.policy import SIGNALS
    from activeslam.robustness import PerturbedPolicy, make_perturbation

    if isinstance(checkpoint, str) and checkpoint in BASELINES:
        return "baseline", "greedy", cfg.threshold, make_baseline(checkpoint)
    actor = checkpoint if isinstance(checkpoint, torch.nn.Module) else load_actor(checkpoint)
    tau = cfg.threshold if threshold is None else threshold
    if cfg.mode == "override" and tau is None:
        raise ConfigError("override mode needs a threshold (or calibration on the clean level)")
    options: dict[str, Any] = {}
    if noise in ("pgd", "stealth", "smooth_pgd"):
        options = {"steps": cfg.pgd_steps, "step_size": cfg.pgd_step_size}
    if noise == "stealth":
        options["penalty"] = cfg.stealth_penalty
    pert = make_perturbation(noise, level, clip_min=cfg.clip_min, **options)
    # every signal, sigma_hat (the non-learned bar) included, of the frame the actor sees
    policy = ActorPolicy(actor, cfg.mode, threshold=OVERRIDE_THRESHOLD if tau is None else tau,
                         risk=cfg.risk, variance=cfg.variance,
                         signals=SIGNALS if cfg.variance else ())  # fmt: skip
    return actor.kind, cfg.mode, tau, PerturbedPolicy(policy, pert)


class _Trace:
    """Robot 0's first epoch: true poses, collision steps, and one clean/seen frame."""

    def __init__(self, label: str, sample_step: int):
        self.label, self.sample_step = label, sample_step
        self.poses: list[np.ndarray] = []
        self.collided_at: list[int] = []
        self.sample: tuple[np.ndarray, np.ndarray] | None = None

    def add(self, step, policy) -> None:
        self.poses.append(np.asarray(step.info["pose"][0], dtype=np.float64).copy())
        if step.terminated[0] and step.valid[0]:
            self.collided_at.append(step.t)
        frames = getattr(policy, "last_frames", None)
        if step.t == self.sample_step and frames is not None:
            self.sample = (frames[0][0, 0].copy(), frames[1][0, 0].copy())

    def finish(self, env) -> dict[str, Any]:
        occ = env.occupancy_map(0)
        return {
            "label": self.label,
            "epoch": 0,
            "poses": np.asarray(self.poses),
            "collisions": np.asarray(self.collided_at, dtype=np.int64),
            "map_data": occ.data,
            "map_origin": np.asarray(occ.origin),
            "map_resolution": float(occ.resolution),
            "frame_clean": None if self.sample is None else self.sample[0],
            "frame_seen": None if self.sample is None else self.sample[1],
        }


def env_kwargs(checkpoint, cfg: EvalConfig) -> dict[str, Any]:
    kwargs = dict(cfg.env)
    kwargs.setdefault("world", cfg.world or checkpoint_world(checkpoint))
    kwargs["max_episode_steps"] = cfg.epoch_steps
    if cfg.protocol == "v2":  # a crash respawns at a random pose; noisy wheels
        kwargs.setdefault("spawn", "random")
        kwargs.setdefault("spawn_clearance", cfg.spawn_clearance)
        kwargs.setdefault("sim", {"robot": {"actuation_noise": cfg.actuation_noise}})
    return kwargs


def start_options(env, cfg: EvalConfig, ids: list[int]) -> dict[str, Any] | None:
    """Protocol v2: the epochs' start poses (level-independent); thesis: the env's spawn."""
    if cfg.protocol != "v2":
        return None
    return {"poses": v2_spawns(env.world, cfg.seed, ids, cfg.spawn_clearance)}


def run_level(
    checkpoint, cfg: EvalConfig, noise: str, level: float, threshold: float | None = None
) -> LevelRun:
    """Evaluate one level (see :mod:`activeslam.apps.evaluation`)."""
    from activeslam.envs import ActiveSLAMVectorEnv

    torch.set_num_threads(cfg.threads)
    kind, mode, tau, policy = level_policy(checkpoint, cfg, noise, level, threshold)
    label = level_label(noise, level)
    out = _LevelAccumulator(label, noise, level)
    envs: dict[int, Any] = {}
    t0 = time.perf_counter()
    for start in range(0, cfg.epochs, cfg.robots):
        ids = list(range(start, min(start + cfg.robots, cfg.epochs)))
        if len(ids) not in envs:
            envs[len(ids)] = ActiveSLAMVectorEnv(len(ids), **env_kwargs(checkpoint, cfg))
        env = envs[len(ids)]
        seeds = [eval_seed(cfg.seed, noise, level, e) for e in ids]
        rollout = Rollout(env, policy)
        rollout.reset(seeds, options=start_options(env, cfg, ids))
        spawns = np.asarray(rollout.info["pose"], dtype=np.float64).copy()
        stats, frames = EpochStats(len(ids)), FrameLog(cfg.epoch_steps, len(ids))
        trace = _Trace(label, min(10, cfg.epoch_steps - 1)) if start == 0 else None
        for step in rollout.run(cfg.epoch_steps):
            stats.add(step)
            frames.add(step)
            if trace is not None:
                trace.add(step, policy)
        if trace is not None:
            out.trajectory = trace.finish(env)
        out.add_round(ids, seeds, spawns, stats, frames)
    for env in envs.values():
        env.close()
    return out.finish(kind, mode, tau, time.perf_counter() - t0)


class _LevelAccumulator:
    """Collects the rounds of robot-epochs of one level into a :class:`LevelRun`."""

    def __init__(self, label: str, noise: str, level: float):
        self.label, self.noise, self.level = label, noise, float(level)
        self.records: list[EpochRecord] = []
        self.variance: list[np.ndarray] = []
        self.epoch: list[np.ndarray] = []
        self.signals: dict[str, list[np.ndarray]] = {}
        self.trajectory: dict[str, Any] = {}
        self.env_steps = 0

    def add_round(self, ids, seeds, spawns, stats: EpochStats, frames: FrameLog) -> None:
        self.env_steps += frames.steps * len(ids)
        variance, snr = stats.mean_variance(), stats.mean_snr_db()
        for j, e in enumerate(ids):
            n_valid = int(frames.valid[:, j].sum())
            has_var = "variance" in frames.names
            self.variance.append(
                frames.robot("variance", j) if has_var else np.zeros(n_valid, np.float32)
            )
            self.epoch.append(np.full(n_valid, e, dtype=np.int32))
            for name in frames.names:
                if name not in _NOT_SIGNALS:
                    self.signals.setdefault(name, []).append(frames.robot(name, j))
            self.records.append(EpochRecord(
                label=self.label, noise=self.noise, level=self.level, epoch=e,
                env_seed=seeds[j], return_=float(stats.returns[j]),
                collisions=int(stats.collisions[j]), coverage=float(stats.coverage[j]),
                variance=float(variance[j]), snr_db=snr[j], overrides=int(stats.overrides[j]),
                frames=int(stats.frames[j]), spawn=tuple(float(v) for v in spawns[j]),
            ))  # fmt: skip

    def finish(self, kind: str, mode: str, tau: float | None, seconds: float) -> LevelRun:
        def cat(parts, dtype):
            return np.concatenate(parts) if parts else np.zeros(0, dtype)

        return LevelRun(
            label=self.label, noise=self.noise, level=self.level, kind=kind, mode=mode,
            threshold=tau, records=self.records,
            frame_variance=cat(self.variance, np.float32), frame_epoch=cat(self.epoch, np.int32),
            frame_signals={k: np.concatenate(v) for k, v in self.signals.items()},
            trajectory=self.trajectory,
            timing=Timing(seconds, self.env_steps, self.env_steps / max(seconds, 1e-9)),
        )  # fmt: skip
