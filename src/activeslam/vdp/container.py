"""Sequential container for VDP layers."""

from __future__ import annotations

from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian, as_gaussian
from activeslam.vdp.losses import kl_divergence


class VDPSequential(nn.Sequential):
    """``nn.Sequential`` passing one :class:`Gaussian` from layer to layer.

    A plain tensor input is a deterministic Gaussian (zero variance). ``kl()`` is
    :func:`activeslam.vdp.kl_divergence` of the container (sum over its layers).
    """

    def forward(self, x: Gaussian | Tensor) -> Gaussian:  # type: ignore[override]
        x = as_gaussian(x)
        for layer in self:
            x = layer(x)
        return x

    def kl(self) -> Tensor:
        """Sum of the closed-form KL of every variational layer inside (nats)."""
        return kl_divergence(self)
