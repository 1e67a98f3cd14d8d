"""Monte Carlo over weight samples of a VDP network: the reference VDP's moments approximate.

A VDP network defines a posterior over its weights: in every variational layer
(:class:`~activeslam.vdp.VDPConv2d`, :class:`~activeslam.vdp.VDPLinear`) the weights are
w ~ N(M, s) with M the layer's ``weight`` and s = softplus(rho) the **variance**
(:mod:`activeslam.vdp.posterior`), one per output unit (``variance="unit"``: shape (out,),
shared by the unit's weights) or one per weight (``"weight"``); the bias is a point
estimate unless the layer has ``bias_rho`` (then b ~ N(bias, softplus(bias_rho))). Layers
are independent of each other. VDP propagates the first two moments of the output under
this posterior (approximately after the first nonlinearity); a Monte Carlo estimate draws
weights W = M + sqrt(s) * eps, eps ~ N(0, I), and runs the network's deterministic mean
path with them (:func:`~activeslam.vdp.mean_only`; batch-norm with its running statistics
and dropout off, i.e. eval mode), once per sample.

* :func:`sample_weights`: one draw of every variational layer's weights (and biases with a
  variance), as a ``{parameter name: tensor}`` dict;
* :func:`sampled_forward`: the mean path of the network with those weights
  (``torch.func.functional_call``: the network's own parameters are not touched);
* :func:`monte_carlo`: ``n`` draws stacked, ``(n, *output shape)``; one weight draw is
  shared by the whole batch (each frame's marginal is the posterior's; frames of one draw
  are correlated, as they are under the posterior).

Layers with ``deterministic=True`` (no ``rho``) keep their means.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.func import functional_call

from activeslam.vdp.gaussian import Gaussian
from activeslam.vdp.mean_only import mean_only
from activeslam.vdp.posterior import VariationalLayer

__all__ = ["monte_carlo", "sample_weights", "sampled_forward", "weight_std"]


def weight_std(layer: VariationalLayer) -> Tensor:
    """sqrt(softplus(rho)), shaped to broadcast against ``layer.weight``."""
    s = layer.weight_var()
    if layer.variance == "unit":
        s = s.view(-1, *([1] * (layer.weight.dim() - 1)))
    return s.sqrt()


def sample_weights(net: nn.Module, generator: torch.Generator | None = None) -> dict[str, Tensor]:
    """One draw of the weight posterior: ``{"<layer>.weight": M + sqrt(s) eps, ...}`` for every
    variational layer with variances (and ``"<layer>.bias"`` where it has ``bias_rho``)."""
    out: dict[str, Tensor] = {}
    with torch.no_grad():
        for name, m in net.named_modules():
            if not isinstance(m, VariationalLayer) or m.rho is None:
                continue
            prefix = f"{name}." if name else ""
            w = m.weight
            eps = torch.randn(w.shape, generator=generator, dtype=w.dtype, device=w.device)
            out[prefix + "weight"] = w + weight_std(m) * eps
            if m.bias_rho is not None and m.bias is not None:
                b = m.bias
                eps = torch.randn(b.shape, generator=generator, dtype=b.dtype, device=b.device)
                out[prefix + "bias"] = b + F.softplus(m.bias_rho).sqrt() * eps
    return out


def sampled_forward(net: nn.Module, weights: dict[str, Tensor], x) -> Tensor:
    """The mean of ``net(x)`` (its deterministic mean path, no gradient) with ``weights``
    replacing the named parameters. Runs in the network's current mode."""
    with torch.no_grad(), mean_only():
        out = functional_call(net, weights, (x,))
    return out.mean if isinstance(out, Gaussian) else out


def monte_carlo(
    net: nn.Module,
    x,
    n: int,
    generator: torch.Generator | None = None,
    transform: Callable[[Tensor], Tensor] | None = None,
) -> Tensor:
    """``n`` outputs of ``net`` on ``x``, each with its own weight draw: ``(n, *out.shape)``.

    The network runs in eval mode (batch-norm running statistics, dropout off); its
    modules' modes are restored afterwards. ``transform`` (e.g. a softmax) is applied to
    each output before stacking.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    modes = {m: m.training for m in net.modules()}
    net.eval()
    try:
        outs = []
        for _ in range(n):
            y = sampled_forward(net, sample_weights(net, generator), x)
            outs.append(y if transform is None else transform(y))
    finally:
        for m, mode in modes.items():
            m.training = mode
    return torch.stack(outs)
