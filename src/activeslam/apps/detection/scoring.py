"""Score frames with a method's policy: its named per-frame signals, plus sigma_hat."""

from __future__ import annotations

import numpy as np
import torch

from activeslam.agents.noise_estimate import immerkaer_sigma

__all__ = ["score_frames"]

_BATCH = 200


def score_frames(
    policy, frames: np.ndarray, signals: tuple[str, ...], seed: int
) -> dict[str, np.ndarray]:
    """``signals`` of ``policy.act`` on each frame, and ``sigma_hat`` (Immerkaer 1996) of the
    frame itself; a sampling policy draws from streams seeded by ``(seed, frame index)``."""
    parts: dict[str, list[np.ndarray]] = {s: [] for s in (*signals, "sigma_hat")}
    for start in range(0, len(frames), _BATCH):
        x = torch.from_numpy(np.ascontiguousarray(frames[start : start + _BATCH]))
        policy.reset([int(seed) * 1_000_003 + start + i for i in range(len(x))])
        with torch.no_grad():
            choice = policy.act(x)
        for s in signals:
            parts[s].append(np.asarray(choice.signals[s], dtype=np.float64))
        parts["sigma_hat"].append(np.asarray(immerkaer_sigma(x.numpy()), dtype=np.float64))
    return {s: np.concatenate(v) for s, v in parts.items()}
