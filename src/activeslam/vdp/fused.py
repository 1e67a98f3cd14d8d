"""Fused VDP blocks: the same function as their layers, less work (docs/vdp.md "Performance").

**conv -> activation -> batch-norm -> max-pool** (:func:`conv_act_bn_pool`).

The same function as the four layers one after the other (DESIGN.md "Convolution",
"Elementwise activation", "Max-pool"; thesis eq 3.5; the batch-norm of the thesis code),
computed with less work. With mu_c, v_c the convolution's output mean and variance,
a_c^2 = gamma_c^2 / (running_var_c + eps) the batch-norm's variance scale and i(p) the
argmax, over pool window p, of the *post-batch-norm* mean z = bn(f(mu_c)):

    mean'_p = z_{i(p)}                                  (computed in full, as unfused)
    v'_p    = v_c[i(p)] * f'(mu_c[i(p)])^2 * a_c^2

Everything after the convolution is elementwise on the variance, so it commutes with the
gather of the max-pool: the block evaluates it at the pooled positions only (a quarter of
them for a 2x2 pool), with the same operations in the same order, so the forward values are
the unfused ones bit for bit. When the input is deterministic and the convolution has
``variance="unit"`` (layer 1 of the thesis actor), v_c = s_j patchsum(mu^2) (+ s_b) comes
from one channel shared by all kernels, so no full-resolution variance is formed at all.

Training (grad enabled) with the thesis's ELU (alpha = 1, ``VDPELU.fast_path``): two
autograd Functions share one small record so that the variance path's gradient w.r.t. the
gathered means, 2 v_p dv'_p g_p^2 1[mu_p < 0] (the same formula as ``_Elu1Taylor``), is
scatter-added in place into the mean path's ELU gradient, instead of autograd's
full-resolution zeros + scatter + sum for the gather. Both are once-differentiable.

Forward pre-hooks registered on the batch-norm module still run, before its statistics are
read, with ``(Gaussian(f(mu_c)),)``: the batch-norm input's mean; its variance is not
formed at full resolution, so the hook sees none. A hook that returns a replacement input
is refused (set ``VDPSequential.fuse = False`` for that). Other hooks on the four modules
(or global module hooks) disable the fusion, so they run exactly as registered.

**flatten(full=True) -> linear** (:func:`flatten_linear`): a diagonal input flattened to
the full covariance diag(v) gives the linear layer M diag(v) M^T, which ``VDPLinear``
computes as (M * v) M^T from the variances directly (DESIGN.md "Linear"); the n x n
``diag_embed`` is never formed. Same values up to the summation order of the matmul.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn
from torch.autograd.function import once_differentiable
from torch.nn.modules import module as _module

from activeslam.vdp.activations import VDPELU, _Taylor
from activeslam.vdp.conv import VDPConv2d
from activeslam.vdp.flatten import VDPFlatten
from activeslam.vdp.gaussian import Gaussian, as_gaussian
from activeslam.vdp.linear import VDPLinear
from activeslam.vdp.normalization import VDPBatchNorm2d
from activeslam.vdp.pooling import VDPMaxPool2d

__all__ = ["conv_act_bn_pool", "flatten_linear", "fusable", "fusable_flatten_linear"]


def _hooked(m: nn.Module, allow_pre: bool = False) -> bool:
    return bool(
        m._forward_hooks
        or m._backward_hooks
        or m._backward_pre_hooks
        or m._forward_pre_hooks_with_kwargs
        or (m._forward_pre_hooks and not allow_pre)
    )


def _global_hooks() -> bool:
    return bool(
        _module._global_forward_hooks
        or _module._global_forward_pre_hooks
        or _module._global_backward_hooks
        or _module._global_backward_pre_hooks
    )


def fusable(conv: nn.Module, act: nn.Module, bn: nn.Module, pool: nn.Module) -> bool:
    """True when the four modules can run as :func:`conv_act_bn_pool`: a variational
    diagonal ``VDPConv2d``, a Taylor activation, ``VDPBatchNorm2d`` and ``VDPMaxPool2d``,
    none deterministic, no hooks but forward pre-hooks on the batch-norm."""
    return (
        isinstance(conv, VDPConv2d)
        and conv.rho is not None
        and not conv.spatial
        and isinstance(act, _Taylor)
        and not act.deterministic
        and isinstance(bn, VDPBatchNorm2d)
        and not bn.deterministic
        and isinstance(pool, VDPMaxPool2d)
        and not pool.deterministic
        and not (_hooked(conv) or _hooked(act) or _hooked(pool) or _hooked(bn, True))
        and not _global_hooks()
    )


def _run_pre_hooks(bn: nn.Module, y: Tensor) -> None:
    args = (Gaussian(y),)
    for hook in bn._forward_pre_hooks.values():
        if hook(bn, args) is not None:
            raise RuntimeError(
                "a forward pre-hook of a fused VDPBatchNorm2d returned a new input; "
                "set VDPSequential.fuse = False to run the layers one by one"
            )


def _gather(t: Tensor, flat: Tensor, shape: tuple[int, ...]) -> Tensor:
    """t (B, C or 1, H, W) at the per-channel flat indices ``flat`` (B, C, P')."""
    b, c, _ = flat.shape
    return t.expand(b, c, -1, -1).reshape(b, c, -1).gather(2, flat).reshape(shape)


class _Tap:
    """The variance path's gradient at the pooled positions, for one backward pass."""

    __slots__ = ("flat", "grad", "task")

    def __init__(self) -> None:
        self.flat: Tensor | None = None
        self.grad: Tensor | None = None
        self.task = -1


def _pooled_elu1_g2(y: Tensor, flat: Tensor, shape) -> tuple[Tensor, Tensor]:
    """y = elu(mu) at the pooled positions ``flat`` and g^2 there, g = min(y + 1, 1) =
    elu'(mu) for alpha = 1."""
    yp = y.reshape(flat.shape[0], flat.shape[1], -1).gather(2, flat).reshape(shape)
    g = (yp + 1.0).clamp(max=1.0)
    return yp, g * g


class _Elu1Mean(torch.autograd.Function):
    """y = elu(mu) (alpha 1). Backward: autograd's elu gradient of the mean path, plus the
    gradient that :class:`_Elu1PooledVar` left in ``tap`` during this backward pass,
    scatter-added at the pooled positions (in place)."""

    @staticmethod
    def forward(ctx, mu: Tensor, tap: _Tap) -> Tensor:
        ctx.save_for_backward(mu)
        ctx.tap = tap
        return F.elu(mu)

    @staticmethod
    @once_differentiable
    def backward(ctx, dy: Tensor):
        (mu,) = ctx.saved_tensors
        dmu = torch.ops.aten.elu_backward(dy, 1.0, 1.0, 1.0, False, mu)
        tap: _Tap = ctx.tap
        if tap.grad is not None and tap.task == torch._C._current_graph_task_id():
            b, c = dmu.shape[:2]
            dmu.view(b, c, -1).scatter_add_(2, tap.flat, tap.grad)
        tap.grad = None
        return dmu, None


class _Elu1PooledVar(torch.autograd.Function):
    """(y, v_p) -> v_p * g_p^2, g_p = min(y_p + 1, 1) = elu'(mu_p), y_p = y at ``flat``.

    Backward: d v_p = dv' g_p^2; the gradient w.r.t. mu_p (threshold at y_p < 0, i.e.
    mu_p < 0) goes to ``tap`` for :class:`_Elu1Mean`, none to y itself.
    """

    @staticmethod
    def forward(ctx, y: Tensor, vp: Tensor, flat: Tensor, tap: _Tap) -> Tensor:
        ctx.set_materialize_grads(False)
        yp, g2 = _pooled_elu1_g2(y, flat, vp.shape)
        ctx.save_for_backward(vp, yp, g2)
        ctx.tap = tap
        tap.flat = flat
        return vp * g2

    @staticmethod
    @once_differentiable
    def backward(ctx, dout: Tensor | None):
        if dout is None:  # the loss does not reach the variance: nothing to tap
            return None, None, None, None
        vp, yp, g2 = ctx.saved_tensors
        dv = dout * g2
        if ctx.needs_input_grad[0]:
            tap: _Tap = ctx.tap
            curv = torch.ops.aten.threshold_backward(dv * vp * 2.0, -yp, 0.0)
            tap.grad = curv.reshape(tap.flat.shape)
            tap.task = torch._C._current_graph_task_id()
        return None, dv if ctx.needs_input_grad[1] else None, None, None


def _elu1(act: nn.Module) -> bool:
    return isinstance(act, VDPELU) and act.fast_path and act.alpha == 1.0


def _elu1_pooled_var(y: Tensor, vp: Tensor, flat: Tensor) -> Tensor:
    """:class:`_Elu1PooledVar`'s forward in plain ops (no autograd record needed)."""
    return vp * _pooled_elu1_g2(y, flat, vp.shape)[1]


def conv_act_bn_pool(
    conv: VDPConv2d,
    act: _Taylor,
    bn: VDPBatchNorm2d,
    pool: VDPMaxPool2d,
    x: Gaussian | Tensor,
) -> Gaussian:
    """``pool(bn(act(conv(x))))`` with the variances evaluated at the pooled argmax only."""
    x = as_gaussian(x)
    sparse = x.is_deterministic and conv.variance == "unit"
    if sparse:
        mu = conv._conv(x.mean, conv.weight, conv.bias)
        patch = conv._patchsum(x.mean * x.mean)  # (B, 1, H', W'): v_c = s_j * patch
        vconv = None
    else:
        out = conv._forward_diag(x)
        mu, vconv = out.mean, out.var
    elu1 = _elu1(act)
    tap = _Tap() if elu1 and torch.is_grad_enabled() and mu.requires_grad else None
    y = act._value(mu) if tap is None else _Elu1Mean.apply(mu, tap)
    _run_pre_hooks(bn, y)
    a2 = 1.0 / bn._denominator(y)  # read before this call's running-statistics update
    if bn.weight is not None:
        a2 = a2 * bn.weight * bn.weight
    z = nn.BatchNorm2d.forward(bn, y)
    mean, idx = pool._pool(z, True)
    b, c, h, w = mean.shape
    flat = idx.reshape(b, c, h * w)
    if vconv is None:
        var = _gather(patch, flat, mean.shape) * conv.weight_var().view(1, -1, 1, 1)
        bv = conv._bias_var()
        if bv is not None:
            var = var + bv.view(1, -1, 1, 1)
    else:
        var = _gather(vconv, flat, mean.shape)
    if tap is not None:
        var = _Elu1PooledVar.apply(y, var, flat, tap)
    elif elu1:
        var = _elu1_pooled_var(y, var, flat)
    else:
        _, g = act._value_and_grad(_gather(mu, flat, mean.shape))
        var = var * (g * g)
    return Gaussian(mean, var=var * a2.view(1, -1, 1, 1))


def fusable_flatten_linear(flat: nn.Module, lin: nn.Module, x: Gaussian) -> bool:
    """True when ``lin(flat(x))`` can run as :func:`flatten_linear`: a full-covariance
    ``VDPFlatten`` of a diagonal input into a variational ``VDPLinear``, no hooks."""
    return (
        isinstance(flat, VDPFlatten)
        and flat.full
        and not flat.deterministic
        and isinstance(lin, VDPLinear)
        and lin.rho is not None
        and x.var is not None
        and not (_hooked(flat) or _hooked(lin))
        and not _global_hooks()
    )


def flatten_linear(flat: VDPFlatten, lin: VDPLinear, x: Gaussian) -> Gaussian:
    """``lin(flat(x))`` for a diagonal ``x``, without the n x n diagonal covariance."""
    return lin(Gaussian(x.mean.flatten(1), var=x.var.flatten(1)))
