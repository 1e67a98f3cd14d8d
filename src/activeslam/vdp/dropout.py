"""VDP dropout, as in the thesis code.

Training: one Bernoulli keep-mask m (keep probability 1 - p) per element, shared by mean
and variance (inverted dropout):

    mu' = mu * m / (1 - p);   v' = v * m^2 / (1 - p)^2   (spatial cov: Sigma * (m m^T)/(1-p)^2)

Eval: identity. The mask is drawn from ``generator`` when one is given (seeded runs),
otherwise from torch's global generator, like ``nn.Dropout``.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian, as_gaussian


class VDPDropout(nn.Module):
    """Dropout with probability ``p`` on mean and (co)variance alike."""

    def __init__(
        self,
        p: float = 0.5,
        generator: torch.Generator | None = None,
        deterministic: bool = False,
    ) -> None:
        super().__init__()
        if not 0.0 <= p < 1.0:
            raise ValueError(f"dropout probability must be in [0, 1), got {p}")
        self.p = float(p)
        self.generator = generator
        self.deterministic = bool(deterministic)

    def mask(self, like: Tensor) -> Tensor:
        """m / (1 - p), m ~ Bernoulli(1 - p), shaped like ``like``."""
        keep = 1.0 - self.p
        m = torch.empty_like(like).bernoulli_(keep, generator=self.generator)
        return m / keep

    def forward(self, x: Gaussian | Tensor) -> Gaussian:
        x = as_gaussian(x)
        if not self.training or self.p == 0.0:
            return Gaussian(x.mean) if self.deterministic else x
        m = self.mask(x.mean)
        if self.deterministic or x.is_deterministic:
            return Gaussian(x.mean * m)
        return x.scaled(x.mean * m, m)

    def extra_repr(self) -> str:
        return f"p={self.p}"
