"""Immerkær's fast estimate of a frame's noise standard deviation.

J. Immerkær, "Fast Noise Variance Estimation", CVIU 64(2):300-302, 1996, eq (3):

    sigma_hat = sqrt(pi / 2) / (6 (W - 2) (H - 2)) * sum_{x, y} |(I * N)(x, y)|

with N = [[1, -2, 1], [-2, 4, -2], [1, -2, 1]] (the difference of two Laplacians, so it
annihilates constants, planes and the bilinear term x y) and a *valid* convolution (the
(H - 2)(W - 2) interior pixels). For iid N(0, sigma^2) noise, (N * n) is Gaussian with
variance 36 sigma^2, whose mean absolute value is 6 sigma sqrt(2 / pi): hence the factor.

It lives beside :class:`~activeslam.agents.ActorPolicy` (its ``input_noise`` and
``sigma_hat`` signal) so that both the agents and the robustness study can import it.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

__all__ = ["IMMERKAER_KERNEL", "immerkaer_sigma"]

IMMERKAER_KERNEL = ((1.0, -2.0, 1.0), (-2.0, 4.0, -2.0), (1.0, -2.0, 1.0))
"""Immerkær's mask N (symmetric: convolution and correlation agree)."""


def _frames(x, ndim: int):
    """(B, H, W) view of (B, 1, H, W) or (B, H, W) frames."""
    if ndim == 4 and x.shape[1] == 1:
        return x[:, 0]
    if ndim == 3:
        return x
    raise ValueError(f"immerkaer_sigma: expected (B, 1, H, W) or (B, H, W), got {tuple(x.shape)}")


def _scale(h: int, w: int) -> float:
    if h < 3 or w < 3:
        raise ValueError(f"immerkaer_sigma: frames must be at least 3 x 3, got {h} x {w}")
    return math.sqrt(math.pi / 2) / (6.0 * (w - 2) * (h - 2))


def _torch_sigma(x: torch.Tensor) -> torch.Tensor:
    f = _frames(x, x.dim())
    dtype = f.dtype if f.is_floating_point() else torch.float64
    f = f.to(dtype)
    k = torch.tensor(IMMERKAER_KERNEL, dtype=dtype, device=f.device).view(1, 1, 3, 3)
    resp = F.conv2d(f.unsqueeze(1), k)  # valid: (B, 1, H - 2, W - 2)
    return resp.abs().sum((1, 2, 3)) * _scale(f.shape[-2], f.shape[-1])


def _numpy_sigma(x: np.ndarray) -> np.ndarray:
    f = _frames(np.asarray(x), np.ndim(x))
    f = f.astype(f.dtype if np.issubdtype(f.dtype, np.floating) else np.float64, copy=False)
    h, w = f.shape[-2:]
    scale = _scale(h, w)
    resp = np.zeros((f.shape[0], h - 2, w - 2), dtype=f.dtype)
    for i, row in enumerate(IMMERKAER_KERNEL):
        for j, c in enumerate(row):
            resp += f.dtype.type(c) * f[:, i : i + h - 2, j : j + w - 2]
    return (np.abs(resp).sum((1, 2)) * scale).astype(f.dtype, copy=False)


def immerkaer_sigma(x):
    """Per-frame noise sigma (B,) of (B, 1, H, W) or (B, H, W) frames (Immerkær 1996, eq 3).

    A torch tensor gives a differentiable torch tensor, a numpy array a numpy array, both
    in the input's floating dtype (integers: float64). Units: those of the frame (m).
    """
    if isinstance(x, torch.Tensor):
        return _torch_sigma(x)
    return _numpy_sigma(x)
