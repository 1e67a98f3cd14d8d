"""ONNX export of VDP layers (activeslam.agents.onnx_export): onnxruntime against eager
PyTorch, mean and variance, one case per layer type and fused block (docs/deploy.md)."""

import numpy as np
import pytest
import torch
from torch import nn

pytest.importorskip("onnxscript")
pytest.importorskip("onnxruntime")

from activeslam.agents import onnx_export as ox  # noqa: E402
from activeslam.vdp import (  # noqa: E402
    Gaussian,
    VDPBatchNorm2d,
    VDPConv2d,
    VDPDropout,
    VDPExactReLU,
    VDPFlatten,
    VDPLinear,
    VDPMaxPool2d,
    VDPReLU,
    VDPSequential,
    VDPSigmoid,
    VDPSoftmax,
    VDPTanh,
)
from activeslam.vdp.activations import VDPELU  # noqa: E402
from activeslam.vdp.softmax import _NEG_OFF  # noqa: E402

MU_ATOL, SIGMA_RTOL = 1e-5, 1e-5  # one layer: float32 rounding is ~4e-7 (docs/deploy.md)


class LayerIO(nn.Module):
    """``layer(Gaussian(mean, var or cov))`` as the tensors (mean, var or cov); without a
    second input the layer sees a deterministic input."""

    def __init__(self, layer: nn.Module, second: str | None = "var") -> None:
        super().__init__()
        self.layer, self.second = layer, second

    def forward(self, mean, second=None):
        x = mean if second is None else Gaussian(mean, **{self.second: second})
        out = self.layer(x)
        return out.mean, out.cov if out.cov is not None else out.var


def _gaussian(shape, cov: bool, seed: int):
    gen = torch.Generator().manual_seed(seed)
    mean = torch.randn(shape, generator=gen)
    if not cov:
        return mean, 0.05 * torch.rand(shape, generator=gen) + 1e-3
    a = torch.randn(*shape, shape[-1], generator=gen) * 0.2
    return mean, a @ a.transpose(-1, -2) + 1e-3 * torch.eye(shape[-1])


def _bn(c: int) -> VDPBatchNorm2d:
    bn = VDPBatchNorm2d(c)
    gen = torch.Generator().manual_seed(c)
    with torch.no_grad():
        bn.running_mean.copy_(torch.randn(c, generator=gen) * 0.1)
        bn.running_var.copy_(torch.rand(c, generator=gen) + 0.5)
        bn.weight.copy_(torch.rand(c, generator=gen) + 0.5)
    return bn.eval()


def _errors(module: nn.Module, inputs, tmp_path, table=None) -> tuple[float, float]:
    """Export ``module`` on a batch of 2 and compare on a batch of 5 (other inputs)."""
    path = tmp_path / "m.onnx"
    names = [f"x{i}" for i in range(len(inputs(2, 0)))]
    if table is not None:
        orig = ox.translations
        ox.translations = lambda: table
    try:
        ox.export_onnx(module, inputs(2, 0), path, input_names=names, output_names=["m", "s"])
    finally:
        if table is not None:
            ox.translations = orig
    x = inputs(5, 1)
    with torch.no_grad():
        want = module(*x)
    got = ox.run_onnx(path, {n: t.numpy() for n, t in zip(names, x, strict=True)})
    assert got[1].shape == tuple(want[1].shape)
    mu = float(np.abs(got[0] - want[0].numpy()).max())
    return mu, ox.relative_cov_error(got[1], want[1].numpy())


def _gaussian_input(shape, cov=False):
    return lambda b, seed: _gaussian((b, *shape), cov, seed)


def _depth_input(shape):
    def make(b, seed):
        gen = torch.Generator().manual_seed(seed)
        return (4.0 * torch.rand((b, *shape), generator=gen),)

    return make


def _case(make, shape, second="var"):
    """(layer factory, inputs(batch, seed), what the second input is: var, cov or None)."""
    if second is None:
        return make, _depth_input(shape), None
    return make, _gaussian_input(shape, cov=second == "cov"), second


def _block(cin: int, k: int):
    return VDPSequential(VDPConv2d(cin, 4, k, padding="same"), VDPELU(), _bn(4), VDPMaxPool2d(2))


CASES = {
    # convolution: the unit variance's patch sum is avg_pool2d(divisor_override=1)
    "conv3x3_unit": _case(lambda: VDPConv2d(2, 4, 3, padding="same"), (2, 8, 8)),
    "conv5x5_unit_deterministic_input": _case(
        lambda: VDPConv2d(1, 4, 5, padding="same"), (1, 8, 8), None
    ),
    "conv3x3_weight": _case(
        lambda: VDPConv2d(2, 3, 3, padding=1, variance="weight", bias_variance=True), (2, 6, 6)
    ),
    "conv_spatial": _case(lambda: VDPConv2d(2, 2, 3, padding=1, spatial=True), (2, 4, 4)),
    "linear_diag": _case(lambda: VDPLinear(6, 3), (6,)),
    "linear_cov": _case(lambda: VDPLinear(4, 3, variance="weight"), (4,), "cov"),
    "elu": _case(VDPELU, (3, 5, 5)),
    "relu": _case(VDPReLU, (3, 5, 5)),
    "tanh": _case(VDPTanh, (3, 5, 5)),
    "sigmoid": _case(VDPSigmoid, (3, 5, 5)),
    "exact_relu": _case(VDPExactReLU, (3, 5, 5)),
    "maxpool": _case(lambda: VDPMaxPool2d(2), (3, 6, 6)),
    "batchnorm": _case(lambda: _bn(3), (3, 5, 5)),
    "dropout_eval": _case(lambda: VDPDropout(0.2), (3, 5, 5)),
    "flatten_full": _case(VDPFlatten, (2, 2, 2)),
    "softmax_cov": _case(VDPSoftmax, (3,), "cov"),
    "softmax_diag": _case(VDPSoftmax, (3,)),
    # fused conv -> ELU -> batch-norm -> max-pool (layer 1: deterministic input; later: diag)
    "fused_block_first": _case(lambda: _block(1, 5), (1, 8, 8), None),
    "fused_block_diag": _case(lambda: _block(2, 3), (2, 8, 8)),
    "fused_flatten_linear": _case(lambda: VDPSequential(VDPFlatten(), VDPLinear(8, 3)), (2, 2, 2)),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_layer_export_matches_eager(name, tmp_path):
    """Each layer type: onnxruntime's mean within 1e-5 and its variance / covariance within
    1e-5 of max |eager| per sample (float32 rounding: at most ~4e-7 here)."""
    torch.manual_seed(0)
    make, inputs, second = CASES[name]
    layer = make().eval()
    with torch.no_grad():  # non-trivial weight variances (rho_init -6.9 gives 1e-3)
        for m in layer.modules():
            for p in (getattr(m, n, None) for n in ("rho", "bias_rho")):
                if isinstance(p, nn.Parameter):
                    p.uniform_(-4.0, -1.0)
    mu, sigma = _errors(LayerIO(layer, second), inputs, tmp_path)
    assert mu <= MU_ATOL and sigma <= SIGMA_RTOL, (name, mu, sigma)


def test_torchlib_avg_pool_drops_divisor_override(tmp_path):
    """The cause of the exported actor's Sigma error: without our avg_pool2d translation
    the convolution's weight-noise term (a sum-pool) is exported as an average."""
    make, inputs, _ = CASES["conv3x3_unit"]
    layer = make().eval()
    table = {k: v for k, v in ox.translations().items() if k != torch.ops.aten.avg_pool2d.default}
    mu, sigma = _errors(LayerIO(layer, "var"), inputs, tmp_path, table=table)
    assert mu <= MU_ATOL and sigma > 1e-2


def test_export_leaves_eager_softmax_working():
    """torch.export traces with placeholder tensors; the softmax's cached constant must not
    keep one (a later eager call would fail or return a placeholder)."""
    _NEG_OFF.clear()
    module = LayerIO(VDPSoftmax(), "var")
    x = _gaussian((2, 3), False, 0)
    torch.export.export(module, x)
    mean, cov = module(*x)
    assert type(cov) is torch.Tensor and torch.isfinite(cov).all()
