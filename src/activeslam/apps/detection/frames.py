"""Frames for the detection study: what a network sees while it drives under protocol v2.

Each robot-epoch starts from its own protocol-v2 spawn (random reachable pose, noisy
wheels; :mod:`activeslam.apps.evaluation.protocol`) and runs ``epoch_steps`` steps of the
driving policy on clean frames; every ``stride``-th valid frame is kept. The kept frames
of an epoch alternate between two halves: ``negatives`` (held-out clean frames) and
``base`` (the frames each shift is applied to), so both halves share the epoch's spawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeslam.apps.evaluation.config import EvalConfig
from activeslam.apps.evaluation.level import env_kwargs, start_options
from activeslam.seeding import derive_seed

__all__ = ["FrameSet", "collect_frames", "DETECT_SALT"]

DETECT_SALT = 0xDE7C
"""Separates the detection study's epoch seeds from the evaluation's."""


@dataclass(frozen=True)
class FrameSet:
    """(N, 1, 32, 32) depth frames [m], each with its epoch and step."""

    frames: np.ndarray
    epoch: np.ndarray
    step: np.ndarray

    def half(self, which: int) -> FrameSet:
        """Every other kept frame of each epoch, starting at its ``which``-th (0 or 1)."""
        keep = np.zeros(len(self.epoch), dtype=bool)
        for e in np.unique(self.epoch):
            idx = np.flatnonzero(self.epoch == e)
            keep[idx[which::2]] = True
        return FrameSet(self.frames[keep], self.epoch[keep], self.step[keep])

    def save(self, path) -> None:
        np.savez_compressed(path, frames=self.frames, epoch=self.epoch, step=self.step)

    @classmethod
    def load(cls, path) -> FrameSet:
        with np.load(path) as z:
            return cls(z["frames"], z["epoch"], z["step"])


def collect_frames(policy, world: str, *, epochs: int, epoch_steps: int, stride: int,
                   seed: int, first_epoch: int = 0) -> FrameSet:  # fmt: skip
    """Drive ``policy`` for ``epochs`` protocol-v2 robot-epochs (all robots at once) in
    ``world`` and keep every ``stride``-th valid frame (epochs numbered from
    ``first_epoch``, so two worlds of one network get distinct epoch ids)."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.rollout import Rollout

    cfg = EvalConfig(protocol="v2", world=world, epochs=epochs, epoch_steps=epoch_steps,
                     robots=epochs, seed=seed)  # fmt: skip
    env = ActiveSLAMVectorEnv(epochs, **env_kwargs(None, cfg))
    ids = list(range(epochs))
    rollout = Rollout(env, policy)
    rollout.reset([derive_seed(seed, DETECT_SALT, e) for e in ids],
                  options=start_options(env, cfg, ids))  # fmt: skip
    frames, epoch, step = [], [], []
    try:
        for s in rollout.run(epoch_steps):
            if s.t % stride:
                continue
            obs = np.asarray(s.obs["depth"] if isinstance(s.obs, dict) else s.obs)
            valid = np.flatnonzero(s.valid)
            frames.append(obs[valid].astype(np.float32))
            epoch.append(valid + first_epoch)
            step.append(np.full(valid.size, s.t))
    finally:
        env.close()
    return FrameSet(np.concatenate(frames), np.concatenate(epoch), np.concatenate(step))
