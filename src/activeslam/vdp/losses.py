"""Losses for VDP networks: KL of the weight posterior, Gaussian NLL, ELBO.

Reduction conventions (one each, everywhere):

* :func:`kl_divergence` **sums** the closed-form KL (nats) over all variational layers.
* :func:`gaussian_nll` returns the **mean over the batch** of the per-sample NLL
  (``reduction="sum"`` / ``"none"`` available); no 0.5 n log(2 pi) constant, as in
  the thesis code (docs/design.md, "VDP formulas").
* :func:`elbo_loss` = NLL (batch mean) + kl_weight * KL (sum): with N training samples per
  epoch, kl_weight = 1/N is the per-sample negative ELBO; the thesis code's actor uses
  0.5 * (NLL + 1e-3 KL), i.e. 0.5 * elbo_loss(..., kl_weight=1e-3).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian
from activeslam.vdp.posterior import VariationalLayer

REDUCTIONS = ("mean", "sum", "none")


def kl_divergence(module: nn.Module) -> Tensor:
    """Sum of ``kl()`` over every :class:`VariationalLayer` in ``module`` (itself included).

    Zero (a 0-dim tensor) when there is none; layers of different dtypes sum in the
    promoted dtype.
    """
    terms = [m.kl() for m in module.modules() if isinstance(m, VariationalLayer)]
    if not terms:
        p = next(module.parameters(), None)
        return torch.zeros(()) if p is None else p.new_zeros(())
    return torch.stack(terms).sum()


JITTER_TRIES = 4
"""How often :func:`cholesky_with_jitter` raises a failing element's jitter tenfold."""


def cholesky_with_jitter(a: Tensor, eps: float) -> Tensor:
    """Lower Cholesky factor of ``a + eps I`` (batched). A batch element that float
    rounding leaves not positive definite gets its jitter raised tenfold, as GPyTorch's
    ``psd_safe_cholesky`` does, and at least to ten times its rounding scale
    n * machine-eps * max_i a_ii (a singular 1e6-scale covariance, such as a softmax
    output's whose rows sum to zero, rounds to eigenvalues of -0.1 in float32), for up to
    ``JITTER_TRIES`` tries; an element still not positive definite then raises
    :class:`torch.linalg.LinAlgError`. Elements that factor at ``eps`` are exactly
    ``cholesky(a + eps I)``."""
    eye = torch.eye(a.shape[-1], dtype=a.dtype, device=a.device)
    jitter = torch.full(a.shape[:-2], float(eps), dtype=a.dtype, device=a.device)
    rounding = a.shape[-1] * torch.finfo(a.dtype).eps * a.detach().diagonal(dim1=-2, dim2=-1)
    floor = torch.nan_to_num(10.0 * rounding.abs().amax(-1), nan=0.0, posinf=0.0)
    for attempt in range(JITTER_TRIES):
        chol, info = torch.linalg.cholesky_ex(a + jitter[..., None, None] * eye)
        bad = info != 0
        if not bool(bad.any()):
            return chol
        if attempt < JITTER_TRIES - 1:
            jitter = torch.where(bad, torch.maximum(jitter * 10.0, floor), jitter)
    finite = "" if bool(torch.isfinite(a).all()) else " (the input holds NaN or inf)"
    raise torch.linalg.LinAlgError(
        f"cholesky_with_jitter: {int(bad.sum())} matrices not positive definite even with "
        f"jitter {float(jitter[bad].max()):g}{finite}"
    )


def gaussian_nll(
    pred: Gaussian, target: Tensor, eps: float = 1e-3, reduction: str = "mean"
) -> Tensor:
    """NLL of ``target`` (B, n) under N(mean, Sigma + eps I) (docs/design.md, "VDP formulas").

    0.5 (y - mu)^T (Sigma + eps I)^-1 (y - mu) + 0.5 log det(Sigma + eps I), by batched
    Cholesky (:func:`cholesky_with_jitter`: a frame whose Sigma + eps I float rounding
    leaves indefinite gets a larger jitter). ``pred`` may carry a full ``cov`` (B, n, n),
    diagonal ``var`` (B, n), or neither (then Sigma = 0 and the loss is a scaled squared
    error plus a constant).
    """
    if reduction not in REDUCTIONS:
        raise ValueError(f"reduction must be one of {REDUCTIONS}, got {reduction!r}")
    diff = target - pred.mean
    if pred.cov is not None:
        chol = cholesky_with_jitter(pred.cov, eps)
        z = torch.linalg.solve_triangular(chol, diff.unsqueeze(-1), upper=False).squeeze(-1)
        logdet = 2.0 * torch.log(chol.diagonal(dim1=-2, dim2=-1)).sum(-1)
        nll = 0.5 * (z * z).sum(-1) + 0.5 * logdet
    else:
        v = pred.diag() + eps
        nll = 0.5 * (diff * diff / v + torch.log(v)).sum(-1)
    if reduction == "mean":
        return nll.mean()
    if reduction == "sum":
        return nll.sum()
    return nll


def elbo_loss(
    pred: Gaussian,
    target: Tensor,
    module: nn.Module,
    kl_weight: float = 1.0,
    eps: float = 1e-3,
) -> Tensor:
    """Negative ELBO to minimise: gaussian_nll(pred, target) + kl_weight * KL(module)."""
    return gaussian_nll(pred, target, eps=eps) + kl_weight * kl_divergence(module)


def elbo(
    pred: Gaussian,
    target: Tensor,
    module: nn.Module,
    kl_weight: float = 1.0,
    eps: float = 1e-3,
) -> Tensor:
    """ELBO (higher is better) = -elbo_loss(...): expected log-likelihood minus weighted KL."""
    return -elbo_loss(pred, target, module, kl_weight=kl_weight, eps=eps)
