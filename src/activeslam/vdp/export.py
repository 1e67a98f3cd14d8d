"""TorchScript inference export of a VDP network: traced, frozen, checked.

:func:`freeze` turns a network that maps a tensor to a :class:`Gaussian` into a
``torch.jit.ScriptModule`` that maps the same tensor to the pair ``(mean, second)``:
``second`` is the full covariance ``(..., n, n)`` when the network's output carries one,
the diagonal variances (shaped like the mean) when it carries those, and zeros shaped
like the mean for a deterministic output. The module is in eval mode (batch-norm running
statistics, no dropout), runs without Python layer code (about half the eager latency at
batch 1, docs/vdp.md) and can be saved with ``torch.jit.save`` and run where
``activeslam`` is not installed (``torch.jit.load``), e.g. on a robot.

Tracing records the operations of one forward pass, so a branch on the input's values
or batch size would be baked in. VDP layers branch only on settings and map sizes;
``freeze`` checks the traced module against the eager network on the example and on a
second batch size and raises if they disagree.
"""

from __future__ import annotations

import copy
import warnings

import torch
from torch import Tensor, nn

from activeslam.vdp.gaussian import Gaussian

__all__ = ["GaussianOutput", "freeze"]


class GaussianOutput(nn.Module):
    """``net(x)`` as the tensor pair ``(mean, cov or var or zeros)`` (see module docs)."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        out = self.net(x)
        if not isinstance(out, Gaussian):
            raise TypeError(f"freeze: the network returned {type(out).__name__}, not Gaussian")
        if out.cov is not None:
            return out.mean, out.cov
        if out.var is not None:
            return out.mean, out.var
        return out.mean, torch.zeros_like(out.mean)


def freeze(
    net: nn.Module,
    example: Tensor,
    *,
    check_batch: int = 3,
    rtol: float = 1e-4,
    atol: float = 1e-6,
) -> torch.jit.ScriptModule:
    """Trace ``net`` in eval mode on ``example`` (a batch of inputs) and freeze it.

    ``net`` itself is not changed (a deep copy is traced). The result is compared with
    the eager network on ``example`` and on ``check_batch`` inputs (the example's first
    row repeated and perturbed, so a batch size baked into the trace shows); a mismatch
    beyond ``rtol``/``atol`` raises :class:`RuntimeError`.
    """
    if not isinstance(example, Tensor) or example.dim() < 1:
        raise TypeError("freeze: example must be a batched input tensor")
    eager = GaussianOutput(copy.deepcopy(net)).eval()
    with torch.no_grad():
        with warnings.catch_warnings():
            # shape checks inside layers (``if x.shape ...``) are recorded as constants;
            # the check below catches any that would matter
            warnings.simplefilter("ignore", torch.jit.TracerWarning)
            traced = torch.jit.trace(eager, (example,), check_trace=False)
        frozen = torch.jit.freeze(traced.eval())
        gen = torch.Generator().manual_seed(0)
        row = example[:1]
        other = row.expand(check_batch, *row.shape[1:]) * (
            1.0 + 0.1 * torch.rand((check_batch,) + (1,) * (row.dim() - 1), generator=gen)
        )
        for name, x in (("the example", example), (f"a batch of {check_batch}", other)):
            for i, (a, b) in enumerate(zip(eager(x), frozen(x), strict=True)):
                if a.shape != b.shape or not torch.allclose(a, b, rtol=rtol, atol=atol):
                    what = ("mean", "covariance / variance")[i]
                    raise RuntimeError(
                        f"freeze: the traced network's {what} differs from the eager one on "
                        f"{name}; it has a branch on values or batch size that tracing "
                        "cannot record"
                    )
    return frozen
