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
Reduction convention: **sum** (nats), everywhere. :func:`unit_kl_total` evaluates the
"unit" formula of many layers as one fused op (the same sum, fewer passes over the weights).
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


class _UnitKL(torch.autograd.Function):
    """Sum over layers l of the "unit" KL, with a hand-written backward.

    Per layer (n_l units of dimension d_l, s = softplus(rho)), the formula of
    :meth:`VariationalLayer.kl` summed over its units, regrouped:

        KL_l = 0.5 * (d_l sum_j (s_j / sp2 - ln s_j) + n_l d_l (ln sp2 - 1) + |M_l|^2 / sp2)

    so the weights enter through one squared norm per layer, not one per unit. Backward:
    dKL/dM_l = M_l / sp2 (one pass over each weight), dKL/drho_j = 0.5 d_l (1 / sp2 - 1 / s_j)
    sigmoid(rho_j). The backward is itself made of differentiable ops on the inputs, so
    double backward works (per-weight ops then; one multi-tensor op otherwise).
    """

    @staticmethod
    def forward(ctx, sp2: float, dims: tuple, *tensors: Tensor) -> Tensor:
        n = len(dims)
        weights, rhos = tensors[:n], tensors[n:]
        sizes = [r.shape[0] for r in rhos]
        s = F.softplus(torch.cat(rhos))
        h = s / sp2 - torch.log(s)
        t = torch.stack([part.sum() for part in h.split(sizes)])
        q = torch.stack(torch._foreach_norm(weights)).square()  # the optimisers' multi-tensor op
        d = t.new_tensor(dims)
        const = t.new_tensor([nl * dl for nl, dl in zip(sizes, dims, strict=True)])
        kl = 0.5 * (d * t + const * (math.log(sp2) - 1.0) + q / sp2)
        ctx.sp2, ctx.dims, ctx.sizes = sp2, dims, sizes
        ctx.save_for_backward(*tensors)
        return kl.sum()

    @staticmethod
    def backward(ctx, g: Tensor):
        n = len(ctx.dims)
        tensors = ctx.saved_tensors
        weights, rhos = tensors[:n], tensors[n:]
        rho = torch.cat(rhos)
        s = F.softplus(rho)
        dh = (1.0 / ctx.sp2 - 1.0 / s) * torch.sigmoid(rho) * (0.5 * g)
        c = g / ctx.sp2
        need = ctx.needs_input_grad[2:]
        if torch.is_grad_enabled():  # create_graph: foreach ops have no double backward
            dw = [w * c for w in weights]
        else:
            dw = torch._foreach_mul(weights, c) if any(need[:n]) else [None] * n
        dw = [d if nd else None for d, nd in zip(dw, need[:n], strict=True)]
        parts = zip(dh.split(ctx.sizes), ctx.dims, need[n:], strict=True)
        drho = [part * dl if nd else None for part, dl, nd in parts]
        return (None, None, *dw, *drho)


def unit_kl_total(layers: list[nn.Module]) -> Tensor | None:
    """``sum(m.kl() for m in layers)`` as one fused op (:class:`_UnitKL`), or None when that
    does not apply: every layer must be a ``VariationalLayer`` with ``variance="unit"``, a
    ``rho``, no ``bias_rho``, the base ``kl()``, one shared ``prior_var`` and one dtype and
    device for all weights and ``rho``s.

    The same value as the per-layer sum up to rounding (the regrouped formula sums in
    another order), with the same gradients.
    """
    if not layers:
        return None
    sp2 = getattr(layers[0], "prior_var", None)
    ref = getattr(layers[0], "weight", None)
    for m in layers:
        if not (
            isinstance(m, VariationalLayer)
            and type(m).kl is VariationalLayer.kl
            and m.variance == "unit"
            and m.rho is not None
            and m.bias_rho is None
            and m.prior_var == sp2
            and all(p.dtype == ref.dtype and p.device == ref.device for p in (m.weight, m.rho))
        ):
            return None
    dims = tuple(float(m.weight.shape[1:].numel()) for m in layers)
    return _UnitKL.apply(sp2, dims, *(m.weight for m in layers), *(m.rho for m in layers))
