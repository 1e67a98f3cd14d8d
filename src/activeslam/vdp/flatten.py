"""VDP flatten: (B, C, H, W) -> (B, C*H*W), diagonal (or per-channel) to full covariance.

The mean is flattened in C order, as ``torch.flatten(x, 1)``. With ``full=True`` (default)
the output carries a full covariance (B, n, n): ``diag_embed(var)`` for a diagonal input
and the block-diagonal matrix for a per-channel spatial ``cov`` (B, C, HW, HW); the extra
entries are zeros, nothing is approximated. ``full=False`` keeps diagonal variances
(B, n) (a spatial input loses its cross-pixel terms), which :class:`VDPLinear` accepts
without building the n x n matrix: use it for wide flattens.
"""

from __future__ import annotations

from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian, as_gaussian


class VDPFlatten(nn.Module):
    """Flatten all dims after the batch dim (``start_dim=1``)."""

    def __init__(self, full: bool = True, deterministic: bool = False) -> None:
        super().__init__()
        self.full = bool(full)
        self.deterministic = bool(deterministic)

    def forward(self, x: Gaussian | Tensor) -> Gaussian:
        x = as_gaussian(x)
        mean = x.mean.flatten(1)
        if self.deterministic or x.is_deterministic:
            return Gaussian(mean)
        if not self.full:
            return Gaussian(mean, var=x.diag().flatten(1))
        return Gaussian(mean, cov=x.flat_cov(event_dims=x.mean.dim() - 1))

    def extra_repr(self) -> str:
        return f"full={self.full}"
