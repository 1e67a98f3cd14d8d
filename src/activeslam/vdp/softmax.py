"""VDP softmax (docs/design.md, "VDP formulas"; Dera et al. 2019), first-order Taylor.

    p = softmax(mu);   J = diag(p) - p p^T;   Sigma' = J Sigma J^T

over the last dimension. A diagonal input is Sigma = diag(var). The output is a full
covariance (..., n, n), symmetrised (S + S^T)/2 and always singular (J 1 = 0: the
probabilities sum to one), which is why :func:`gaussian_nll` adds eps I.

Numerics (:mod:`activeslam.vdp.numerics`):

* J's diagonal is p_i (1 - p_i) with 1 - p_i computed as sum_{j != i} p_j, not as
  p_i - p_i^2: for a confident prediction (p_a -> 1) the difference cancels (float32:
  p_a = 0.9994 keeps only 4 digits of 1 - p_a, and 1 - p_a = 0 from p_a > 1 - 6e-8 on).
* |J| has rows of L1 norm 2 p_i (1 - p_i) <= 1/2, so a finite Sigma gives a finite Sigma'.
* The output variances are floored at ``finfo(dtype).tiny`` (max(Sigma'_ii, tiny): a
  non-negative diagonal added, so still PSD): they decay as exp(-2 x logit gap) and reach 0 or a denormal for gaps
  beyond ~44 in float32 (clean frames of the shipped actor have gaps up to ~340). A
  variance at the floor is "below float resolution" (:meth:`Gaussian.unresolved`), not a
  measurement.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian, as_gaussian, symmetrize
from activeslam.vdp.numerics import variance_floor

_NEG_OFF: dict[tuple, Tensor] = {}


def _neg_off(n: int, like: Tensor) -> Tensor:
    """I - 1 1^T (n, n): 0 on the diagonal, -1 elsewhere (cached per n, dtype, device).

    Not cached while ``torch.export`` / ``torch.compile`` trace: the tensor made then is a
    tracing placeholder, which would break every later eager call."""
    key = (n, like.dtype, like.device)
    m = _NEG_OFF.get(key)
    if m is None:
        m = torch.eye(n, dtype=like.dtype, device=like.device) - 1.0
        if not torch.compiler.is_compiling():
            _NEG_OFF[key] = m
    return m


def _neg_jacobian(p: Tensor) -> Tensor:
    """-J = p p^T - diag(p) (..., n, n) of probabilities ``p`` (..., n), with the diagonal
    -p_i sum_{j != i} p_j (no cancellation for p_i -> 1). Symmetric; J Sigma J^T is
    (-J) Sigma (-J), one op cheaper."""
    neg_rest = torch.matmul(p, _neg_off(p.shape[-1], p))  # -sum_{j != i} p_j, no cancelling
    outer = p.unsqueeze(-1) * p.unsqueeze(-2)
    return torch.diagonal_scatter(outer, p * neg_rest, dim1=-2, dim2=-1)


def floor_variances(cov: Tensor) -> Tensor:
    """``cov`` (..., n, n) with its diagonal raised to at least ``finfo.tiny``."""
    d = cov.diagonal(dim1=-2, dim2=-1).clamp(min=variance_floor(cov.dtype))  # NaN stays NaN
    return torch.diagonal_scatter(cov, d, dim1=-2, dim2=-1)


class VDPSoftmax(nn.Module):
    """Softmax over the last dim of mean (..., n); output mean (..., n), cov (..., n, n)."""

    def __init__(self, deterministic: bool = False) -> None:
        super().__init__()
        self.deterministic = bool(deterministic)

    def forward(self, x: Gaussian | Tensor) -> Gaussian:
        x = as_gaussian(x)
        p = torch.softmax(x.mean, dim=-1)
        if self.deterministic or x.is_deterministic:
            return Gaussian(p)
        jac = _neg_jacobian(p)  # -J
        if x.var is not None:
            cov = torch.matmul(jac * x.var.unsqueeze(-2), jac)  # J diag(v) J^T, J symmetric
        else:
            sig: Tensor = x.cov
            if sig.shape[:-1] != p.shape:
                raise ValueError("VDPSoftmax needs a covariance over the last dim of the mean")
            cov = torch.matmul(torch.matmul(jac, sig), jac)
        return Gaussian(p, cov=floor_variances(symmetrize(cov)))
