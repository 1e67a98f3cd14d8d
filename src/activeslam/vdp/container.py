"""Sequential container for VDP layers.

Runs conv -> activation -> batch-norm -> max-pool runs as one fused block
(:mod:`activeslam.vdp.fused`, same function, less work) unless ``fuse`` is False.
"""

from __future__ import annotations

from torch import Tensor, nn

from activeslam.vdp.fused import (
    conv_act_bn_pool,
    flatten_linear,
    fusable,
    fusable_flatten_linear,
)
from activeslam.vdp.gaussian import Gaussian, as_gaussian
from activeslam.vdp.losses import kl_divergence
from activeslam.vdp.mean_only import mean_only_active


class VDPSequential(nn.Sequential):
    """``nn.Sequential`` passing one :class:`Gaussian` from layer to layer.

    A plain tensor input is a deterministic Gaussian (zero variance). ``kl()`` is
    :func:`activeslam.vdp.kl_divergence` of the container (sum over its layers).
    ``fuse`` (default True; settable per instance): run each VDPConv2d -> activation ->
    VDPBatchNorm2d -> VDPMaxPool2d run through :func:`activeslam.vdp.fused.conv_act_bn_pool`
    and each VDPFlatten(full=True) -> VDPLinear of a diagonal input through
    :func:`activeslam.vdp.fused.flatten_linear`; False runs every layer on its own (the
    reference the tests compare against). Same function either way.
    """

    fuse = True
    fuse_min_pixels = 64
    """Fuse a conv block only when its input map has at least this many pixels (H * W):
    on smaller maps the gathers cost about what they save (CPU, docs/vdp.md)."""

    def forward(self, x: Gaussian | Tensor) -> Gaussian:  # type: ignore[override]
        x = as_gaussian(x)
        layers = list(self)
        fuse = self.fuse and not mean_only_active()  # mean only: the plain layers are cheaper
        i = 0
        while i < len(layers):
            if (
                fuse
                and i + 4 <= len(layers)
                and x.mean.shape[-2:].numel() >= self.fuse_min_pixels
                and fusable(*layers[i : i + 4])
            ):
                x = conv_act_bn_pool(*layers[i : i + 4], x)
                i += 4
            elif fuse and i + 2 <= len(layers) and fusable_flatten_linear(*layers[i : i + 2], x):
                x = flatten_linear(*layers[i : i + 2], x)
                i += 2
            else:
                x = layers[i](x)
                i += 1
        return x

    def kl(self) -> Tensor:
        """Sum of the closed-form KL of every variational layer inside (nats)."""
        return kl_divergence(self)
