"""ONNX export of VDP networks and actors (``torch.onnx.export(dynamo=True)``), checked
against the eager network on onnxruntime (docs/deploy.md).

:func:`export_onnx` exports any module mapping tensors to a tuple of tensors, with a
dynamic batch dimension, under ``no_grad`` and ``mean_only(False)`` in eval mode (as
:func:`activeslam.vdp.export.freeze` traces), so the graph carries the variance path in
plain aten ops. Two ops of the VDP layers have no faithful ONNX translation in the
installed exporter (onnxscript's torchlib), so :func:`translations` gives its own:

* ``aten::avg_pool2d`` with ``divisor_override``: torchlib drops the argument and returns
  the *average*. ``VDPConv2d`` computes its patch sum, the s_j patchsum(mu^2 + v) term
  of the variance rule (docs/vdp.md, "What each layer computes"), as a k x k sum-pool,
  ``avg_pool2d(..., divisor_override=1)``; exported by torchlib, that weight-noise term
  came out divided by k^2 (9 or 25) in every convolution, so Sigma was off by 3-6 % of
  max |Sigma| on real frames (17 % in the first report) while mu, which never reads it,
  agreed. Here the sum is AveragePool(count_include_pad=1) x k_h k_w / divisor: with
  ``ceil_mode=False`` no window leaves the padded input, so AveragePool divides by
  k_h k_w everywhere, and the result is the sum up to two roundings.
* ``aten::diagonal_scatter`` (``VDPSoftmax``: the Jacobian's diagonal and the variance
  floor): not in torchlib, and its decomposition (a ``copy_`` into a diagonal view) is
  refused by the exporter. Here: Where(I, src broadcast over columns, input), the same
  values.

:class:`ActorOutputs` is the actor's inference module: mu, Sigma and the logits' mean
and covariance before the softmax (Bayesian), or mu and the logits (deterministic).
"""

from __future__ import annotations

import json
import logging
import os
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from activeslam.runtime.contract import INPUT_NAME, OUTPUTS
from activeslam.vdp import Gaussian, VDPSequential, VDPSoftmax, mean_only
from activeslam.vdp.export import _inference_copy

__all__ = [
    "ActorOutputs",
    "Agreement",
    "OPSET",
    "agreement",
    "export_actor",
    "export_onnx",
    "metadata_json",
    "run_onnx",
    "translations",
]

OPSET = 18
SIGMA_FLOOR = 1e-30
"""Floor of the per-frame scale max |Sigma| in :func:`agreement` (frames whose variances
sit at the float32 floor, 1.2e-38, have no relative precision to compare)."""


# -- translations of the ops torchlib gets wrong or lacks ------------------------------
def _avg_pool2d(
    self,
    kernel_size: Sequence[int],
    stride: Sequence[int] = (),
    padding: Sequence[int] = (0, 0),
    ceil_mode: bool = False,
    count_include_pad: bool = True,
    divisor_override: int | None = None,
):
    """``aten::avg_pool2d`` with ``divisor_override`` honoured (see module docstring)."""
    from onnxscript import opset18 as op

    k = [kernel_size] * 2 if isinstance(kernel_size, int) else list(kernel_size)
    k = k * 2 if len(k) == 1 else k
    s = list(stride) if stride else k
    s = s * 2 if len(s) == 1 else s
    p = [padding] * 2 if isinstance(padding, int) else list(padding)
    p = p * 2 if len(p) == 1 else p
    if divisor_override is not None and ceil_mode:
        raise NotImplementedError("avg_pool2d: divisor_override with ceil_mode=True")
    include_pad = True if divisor_override is not None else bool(count_include_pad)
    y = op.AveragePool(
        self, kernel_shape=k, strides=s, pads=p + p, ceil_mode=int(ceil_mode),
        count_include_pad=int(include_pad),
    )  # fmt: skip
    if divisor_override is None:
        return y
    return op.Mul(y, op.CastLike(float(k[0] * k[1]) / float(divisor_override), y))


def _diagonal_scatter(self, src, offset: int = 0, dim1: int = 0, dim2: int = 1):
    """``aten::diagonal_scatter`` over the last two dims (offset 0): src on the diagonal."""
    import onnx_ir as ir
    from onnxscript import opset18 as op

    rank = len(self.shape)
    if offset != 0 or {dim1 % rank, dim2 % rank} != {rank - 2, rank - 1}:
        raise NotImplementedError("diagonal_scatter: only offset 0 over the last two dims")
    n = self.shape[-1]
    if not isinstance(n, int) or self.shape[-2] != n:
        raise NotImplementedError("diagonal_scatter: needs a static square matrix")
    eye = op.Constant(value=ir.tensor(np.eye(n, dtype=np.bool_)))
    return op.Where(eye, op.Unsqueeze(src, [-1]), self)


def translations() -> dict:
    """The custom translation table for ``torch.onnx.export`` (see module docstring)."""
    return {
        torch.ops.aten.avg_pool2d.default: _avg_pool2d,
        torch.ops.aten.diagonal_scatter.default: _diagonal_scatter,
    }


# -- export ---------------------------------------------------------------------------
def export_onnx(
    module: nn.Module,
    inputs: tuple[Tensor, ...],
    path: str | Path,
    *,
    input_names: Sequence[str],
    output_names: Sequence[str],
    metadata: dict[str, str] | None = None,
) -> Path:
    """Export ``module`` (eval mode, ``no_grad``, with the variance) to ``path`` as one
    ONNX file, the first dim of every input dynamic (``batch``); ``metadata`` goes into
    the model's ``metadata_props``. The file is written to a temporary and renamed."""
    path = Path(path)
    module.eval()
    batch = torch.export.Dim("batch")
    with torch.no_grad(), mean_only(False), _quiet_exporter():
        program = torch.onnx.export(
            module, tuple(inputs), dynamo=True, opset_version=OPSET,
            input_names=list(input_names), output_names=list(output_names),
            dynamic_shapes=tuple({0: batch} for _ in inputs),
            custom_translation_table=translations(), verbose=False,
        )  # fmt: skip
    program.model.metadata_props.update(metadata or {})
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        program.save(tmp, external_data=False)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@contextmanager
def _quiet_exporter() -> Iterator[None]:
    """The exporter's log lines (e.g. 'torchvision is not installed') and torch's internal
    FutureWarnings, silenced for the ``with`` block."""
    log = logging.getLogger("torch.onnx")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning, module=r"torch|copyreg")
            # several inputs share the one batch dim, which the exporter names once
            warnings.filterwarnings("ignore", message=r"# The axis name: ", category=UserWarning)
            yield
    finally:
        log.setLevel(level)


def run_onnx(path: str | Path, feeds: dict[str, np.ndarray], threads: int = 1) -> list[np.ndarray]:
    """The outputs of the ONNX model at ``path`` on onnxruntime's CPU provider."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    return session.run(None, feeds)


# -- agreement ------------------------------------------------------------------------
@dataclass(frozen=True)
class Agreement:
    """onnxruntime against PyTorch on a batch: max |mu_onnx - mu_torch| over all entries,
    and max over frames of max |Sigma_onnx - Sigma_torch| / max(max |Sigma_torch|, floor)
    (None without a covariance output)."""

    frames: int
    mu_abs: float
    sigma_rel: float | None

    def within(self, mu_atol: float = 1e-5, sigma_rtol: float = 1e-4) -> bool:
        ok_sigma = self.sigma_rel is None or self.sigma_rel <= sigma_rtol
        return self.mu_abs <= mu_atol and ok_sigma


def relative_cov_error(got: np.ndarray, want: np.ndarray, floor: float = SIGMA_FLOOR) -> float:
    """max over frames b of max |got_b - want_b| / max(max |want_b|, floor)."""
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    axes = tuple(range(1, want.ndim))
    scale = np.maximum(np.abs(want).max(axis=axes), floor)
    return float((np.abs(got - want).max(axis=axes) / scale).max())


def agreement(got: Sequence[np.ndarray], want: Sequence[Tensor | np.ndarray]) -> Agreement:
    """:class:`Agreement` of outputs ``(mu, Sigma, ...)`` or ``(mu, ...)``: Sigma is the
    second output when it is a batch of square matrices."""
    want = [w.detach().cpu().numpy() if isinstance(w, Tensor) else np.asarray(w) for w in want]
    mu_abs = float(np.abs(np.asarray(got[0], np.float64) - want[0]).max())
    square = len(want) > 1 and want[1].ndim == 3 and want[1].shape[-1] == want[1].shape[-2]
    sigma = relative_cov_error(got[1], want[1]) if square else None
    return Agreement(len(want[0]), mu_abs, sigma)


# -- the actor ------------------------------------------------------------------------
class ActorOutputs(nn.Module):
    """An actor network (a :class:`VDPSequential` ending in :class:`VDPSoftmax`) as the
    tuple of :data:`~activeslam.runtime.contract.OUTPUTS`: (mu, Sigma, logit mean, logit
    covariance) for a Bayesian network, (mu, logits) for a deterministic one."""

    def __init__(self, net: VDPSequential) -> None:
        super().__init__()
        layers = list(net)
        if not isinstance(net, VDPSequential) or not isinstance(layers[-1], VDPSoftmax):
            raise TypeError("ActorOutputs needs a VDPSequential ending in a VDPSoftmax")
        self.body = VDPSequential(*layers[:-1])
        self.body.fuse, self.body.fuse_min_pixels = net.fuse, net.fuse_min_pixels
        self.softmax = layers[-1]

    def forward(self, x: Tensor) -> tuple[Tensor, ...]:
        logits: Gaussian = self.body(x)
        probs: Gaussian = self.softmax(logits)
        if probs.cov is None:
            return probs.mean, logits.mean
        logit_cov = logits.cov if logits.cov is not None else torch.diag_embed(logits.diag())
        return probs.mean, probs.cov, logits.mean, logit_cov


def check_frames(n: int, seed: int = 0, far: float = 4.0) -> Tensor:
    """``n`` synthetic (n, 1, 32, 32) depth frames: uniform in [0.05, far] m with a band
    and random pixels of invalid zeros (the export check's inputs; the acceptance test
    uses real frames)."""
    gen = torch.Generator().manual_seed(seed)
    x = 0.05 + (far - 0.05) * torch.rand(n, 1, 32, 32, generator=gen)
    x[:, :, :6] = 0.0
    return x * (torch.rand(n, 1, 32, 32, generator=gen) > 0.1)


def export_actor(
    actor: nn.Module, path: str | Path, metadata: dict[str, str], *, far: float = 4.0
) -> Agreement:
    """Export ``actor`` (an ``agents.Actor``; its ``net`` is copied, not changed) with
    ``metadata`` and check onnxruntime against the eager copy on synthetic frames at batch
    1 and 5 (:func:`check_frames`) before the file replaces ``path``; a mismatch beyond
    1e-5 (mu, absolute) or 1e-4 (Sigma, relative to max |Sigma| per frame), or a non-finite
    output, raises RuntimeError and leaves ``path`` as it was. Returns the agreement."""
    module = ActorOutputs(_inference_copy(actor.net))
    example = check_frames(2, seed=1, far=far)
    with torch.no_grad(), mean_only(False):
        kind = "bayes" if len(module(example)) == len(OUTPUTS["bayes"]) else "det"
    staged = Path(path).with_name(f".{Path(path).name}.staged")
    try:
        export_onnx(module, (example,), staged, input_names=[INPUT_NAME],
                    output_names=OUTPUTS[kind], metadata=metadata)  # fmt: skip
        results = [_check(module, staged, check_frames(n, seed=n, far=far)) for n in (1, 5)]
        worst = Agreement(
            sum(r.frames for r in results), max(r.mu_abs for r in results),
            None if kind == "det" else max(r.sigma_rel for r in results),
        )  # fmt: skip
        if not worst.within():
            raise RuntimeError(f"export_actor: onnxruntime disagrees with PyTorch ({worst})")
        os.replace(staged, path)
    finally:
        staged.unlink(missing_ok=True)
    return worst


def _check(module: nn.Module, path: str | Path, x: Tensor) -> Agreement:
    """onnxruntime against ``module`` on ``x``; a non-finite output counts as disagreeing."""
    with torch.no_grad(), mean_only(False):
        want = module(x)
    got = run_onnx(path, {INPUT_NAME: x.numpy()})
    if not all(np.isfinite(g).all() for g in got):
        return Agreement(len(x), float("inf"), float("inf"))
    return agreement(got, want)


def metadata_json(value: Any) -> str:
    """A metadata value as compact JSON."""
    return json.dumps(value, separators=(",", ":"), sort_keys=True)
