"""Gaussian weight posterior N(M, s), s = softplus(rho), and its closed-form KL.

Shared by :class:`VDPLinear` and :class:`VDPConv2d`. The means ``M`` are the layer's
``weight`` (PyTorch's default initialisation); the variances are

* ``variance="unit"`` (thesis code, DESIGN.md "weight posterior"): one ``rho`` per output
  unit / per kernel, shape ``(out,)``: all weights of unit j share ``s_j``;
* ``variance="weight"``: one ``rho`` per weight, shaped like ``weight``.

``rho`` starts at ``rho_init = -6.9`` (softplus(-6.9) ~ 1.0e-3, thesis code). The bias is
a point estimate unless ``bias_variance=True`` (then it gets one ``rho`` per unit too).

KL to the prior N(0, prior_var I), per unit of dimension d (DESIGN.md, VDP):
0.5 * (d s / sp2 + |M|^2 / sp2 - d + d ln(sp2 / s)); summed over units and, for
``bias_variance=True``, over biases. Point-estimate parameters contribute nothing.
Reduction convention: **sum** (nats), everywhere. :func:`unit_kl_terms` evaluates the
"unit" formula for many layers in one pass (the same per-layer values, fewer small ops).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

VARIANCE_MODES = ("unit", "weight")


class VariationalLayer(nn.Module):
    """Mixin holding ``rho`` (and ``bias_rho``) next to ``weight``/``bias`` means."""

    weight: nn.Parameter
    bias: nn.Parameter | None
    rho: nn.Parameter | None
    bias_rho: nn.Parameter | None

    def _init_posterior(
        self,
        *,
        variance: str,
        prior_var: float,
        rho_init: float,
        bias_variance: bool,
        deterministic: bool,
    ) -> None:
        if variance not in VARIANCE_MODES:
            raise ValueError(f"variance must be one of {VARIANCE_MODES}, got {variance!r}")
        if prior_var <= 0:
            raise ValueError(f"prior_var must be > 0, got {prior_var}")
        self.variance = variance
        self.prior_var = float(prior_var)
        self.rho_init = float(rho_init)
        self.deterministic = bool(deterministic)
        out = self.weight.shape[0]
        w = self.weight
        if deterministic:
            self.register_parameter("rho", None)
            self.register_parameter("bias_rho", None)
            return
        shape = (out,) if variance == "unit" else tuple(w.shape)
        self.rho = nn.Parameter(torch.full(shape, self.rho_init, dtype=w.dtype, device=w.device))
        if bias_variance and self.bias is not None:
            self.bias_rho = nn.Parameter(
                torch.full((out,), self.rho_init, dtype=w.dtype, device=w.device)
            )
        else:
            self.register_parameter("bias_rho", None)

    def weight_var(self) -> Tensor:
        """s = softplus(rho): shape (out,) for "unit", like ``weight`` for "weight"."""
        if self.rho is None:
            raise ValueError("a deterministic layer has no weight variance")
        return F.softplus(self.rho)

    def kl(self) -> Tensor:
        """Closed-form KL(q || N(0, prior_var I)) of this layer's weights, summed (nats).

        Zero (a 0-dim tensor) for a deterministic layer.
        """
        if self.rho is None:
            return self.weight.new_zeros(())
        sp2 = self.prior_var
        m2 = self.weight.flatten(1).pow(2).sum(1)  # |M_j|^2 per unit
        s = F.softplus(self.rho)
        if self.variance == "unit":
            d = self.weight[0].numel()
            kl = 0.5 * (d * s / sp2 + m2 / sp2 - d + d * (math.log(sp2) - torch.log(s)))
        else:
            sw = s.flatten(1)
            kl = 0.5 * (sw / sp2 - 1.0 + math.log(sp2) - torch.log(sw)).sum(1) + 0.5 * m2 / sp2
        total = kl.sum()
        if self.bias_rho is not None and self.bias is not None:
            sb = F.softplus(self.bias_rho)
            total = (
                total
                + 0.5
                * (sb / sp2 + self.bias.pow(2) / sp2 - 1.0 + math.log(sp2) - torch.log(sb)).sum()
            )
        return total


def unit_kl_terms(layers: list[nn.Module]) -> list[Tensor] | None:
    """``[m.kl() for m in layers]`` computed in one vectorised pass, or None when that does
    not apply (every layer must be a ``VariationalLayer`` with ``variance="unit"``, a
    ``rho``, no ``bias_rho``, the base ``kl()`` and one shared ``prior_var``).

    The per-unit formula is the one of :meth:`VariationalLayer.kl` evaluated elementwise on
    the concatenated units (d, the unit dimension, as a tensor instead of a Python number),
    and each layer's units are summed on their own, so the values are the same.
    """
    if not layers:
        return None
    sp2 = getattr(layers[0], "prior_var", None)
    for m in layers:
        if not (
            isinstance(m, VariationalLayer)
            and type(m).kl is VariationalLayer.kl
            and m.variance == "unit"
            and m.rho is not None
            and m.bias_rho is None
            and m.prior_var == sp2
        ):
            return None
    ref = layers[0].rho
    sizes = [m.rho.shape[0] for m in layers]
    dims = torch.tensor([float(m.weight[0].numel()) for m in layers], dtype=ref.dtype)
    d = dims.to(ref.device).repeat_interleave(torch.tensor(sizes, device=ref.device))
    s = F.softplus(torch.cat([m.rho for m in layers]))
    m2 = torch.cat([m.weight.flatten(1).pow(2).sum(1) for m in layers])
    kl = 0.5 * (d * s / sp2 + m2 / sp2 - d + d * (math.log(sp2) - torch.log(s)))
    return [part.sum() for part in kl.split(sizes)]
