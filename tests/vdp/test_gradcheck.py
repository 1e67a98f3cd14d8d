"""torch.autograd.gradcheck in float64 through every layer and the losses."""

import pytest
import torch
from _vdp_mc import random_spd
from torch.func import functional_call

from activeslam.vdp import (
    VDPELU,
    Gaussian,
    VDPActivation,
    VDPBatchNorm2d,
    VDPConv2d,
    VDPDropout,
    VDPExactReLU,
    VDPFlatten,
    VDPLinear,
    VDPMaxPool2d,
    VDPReLU,
    VDPSigmoid,
    VDPSoftmax,
    VDPTanh,
    gaussian_nll,
)


def _check(layer, mu, second, kind, gen):
    """gradcheck w.r.t. input mean, input (co)variance and every parameter."""
    layer = layer.double()
    names = [n for n, _ in layer.named_parameters()]
    params = [p.detach().clone().requires_grad_(True) for p in layer.parameters()]
    with torch.no_grad():
        for n, p in zip(names, params, strict=True):
            if "rho" in n:
                p.copy_(-1.0 + 0.2 * torch.randn(p.shape, generator=gen, dtype=p.dtype))
    mu = mu.requires_grad_(True)
    second = second.requires_grad_(True)

    def fn(m, s, *ps):
        x = Gaussian(m, var=s) if kind == "var" else Gaussian(m, cov=s)
        out = functional_call(layer, dict(zip(names, ps, strict=True)), (x,))
        sec = out.var if out.var is not None else out.cov
        return out.mean, sec

    assert torch.autograd.gradcheck(fn, (mu, second, *params), atol=1e-6)


def _inputs(gen, shape):
    mu = torch.randn(*shape, generator=gen, dtype=torch.float64)
    mu = mu + 0.2 * torch.sign(mu)  # keep away from ReLU / max-pool kinks
    v = 0.1 + torch.rand(*shape, generator=gen, dtype=torch.float64)
    return mu, v


@pytest.mark.parametrize(
    "make",
    [
        lambda: VDPLinear(4, 3, variance="weight", bias_variance=True),
        lambda: VDPLinear(4, 3),
    ],
)
@pytest.mark.parametrize("kind", ["var", "cov"])
def test_gradcheck_linear(gen, make, kind):
    mu, v = _inputs(gen, (2, 4))
    second = v if kind == "var" else random_spd(2, 4, 4, gen=gen)
    _check(make(), mu, second, kind, gen)


@pytest.mark.parametrize(
    "make",
    [
        lambda: VDPConv2d(2, 2, 3, padding=1),
        lambda: VDPConv2d(2, 2, 3, stride=2, variance="weight", bias_variance=True),
    ],
)
def test_gradcheck_conv_diag(gen, make):
    mu, v = _inputs(gen, (1, 2, 4, 4))
    _check(make(), mu, v, "var", gen)


@pytest.mark.parametrize("variance", ["unit", "weight"])
def test_gradcheck_conv_spatial(gen, variance):
    mu, _ = _inputs(gen, (1, 2, 3, 3))
    cov = random_spd(1, 2, 9, 9, gen=gen)
    _check(VDPConv2d(2, 2, 2, padding=1, spatial=True, variance=variance), mu, cov, "cov", gen)


@pytest.mark.parametrize(
    "make",
    [
        VDPReLU,
        VDPELU,
        lambda: VDPELU(alpha=0.7),
        VDPTanh,
        VDPSigmoid,
        VDPExactReLU,
        lambda: VDPActivation(torch.sin),
    ],
)
@pytest.mark.parametrize("kind", ["var", "cov"])
def test_gradcheck_activations(gen, make, kind):
    mu, v = _inputs(gen, (2, 3))
    second = v if kind == "var" else random_spd(2, 3, 3, gen=gen)
    _check(make(), mu, second, kind, gen)


def test_gradcheck_pool_flatten_bn(gen):
    mu, v = _inputs(gen, (2, 2, 4, 4))
    _check(VDPMaxPool2d(2), mu, v, "var", gen)
    _check(VDPMaxPool2d(2), mu.clone(), random_spd(2, 2, 16, 16, gen=gen), "cov", gen)
    _check(VDPFlatten(), mu.clone(), v.clone(), "var", gen)
    for scale in ("running", "batch"):
        bn = VDPBatchNorm2d(2, var_scale=scale, momentum=0.0)  # momentum 0: stats stay fixed
        _check(bn, mu.clone(), v.clone(), "var", gen)


def test_gradcheck_dropout(gen):
    mu, v = _inputs(gen, (2, 6))
    drop = VDPDropout(0.3)

    def fn(m, s):
        drop.generator = torch.Generator().manual_seed(3)  # same mask every evaluation
        out = drop(Gaussian(m, var=s))
        return out.mean, out.var

    assert torch.autograd.gradcheck(fn, (mu.requires_grad_(), v.requires_grad_()))


@pytest.mark.parametrize("kind", ["var", "cov"])
def test_gradcheck_softmax(gen, kind):
    mu, v = _inputs(gen, (2, 3))
    second = v if kind == "var" else random_spd(2, 3, 3, gen=gen)
    _check(VDPSoftmax(), mu, second, kind, gen)


@pytest.mark.parametrize("kind", ["var", "cov"])
def test_gradcheck_nll(gen, kind):
    mu, v = _inputs(gen, (3, 3))
    second = v if kind == "var" else random_spd(3, 3, 3, gen=gen)
    y = torch.randn(3, 3, generator=gen, dtype=torch.float64)

    def fn(m, s):
        # Cholesky reads one triangle: perturb symmetric matrices only
        pred = Gaussian(m, var=s) if kind == "var" else Gaussian(m, cov=0.5 * (s + s.mT))
        return gaussian_nll(pred, y)

    assert torch.autograd.gradcheck(fn, (mu.requires_grad_(), second.requires_grad_()))


def test_gradcheck_kl():
    layer = VDPLinear(3, 2, variance="weight", bias_variance=True).double()
    wrapper = _KLWrapper(layer)
    names = [f"m.{n}" for n, _ in layer.named_parameters()]
    params = tuple(p.detach().clone().requires_grad_(True) for p in layer.parameters())

    def kl_fn(*ps):
        return functional_call(wrapper, dict(zip(names, ps, strict=True)), ())

    assert torch.autograd.gradcheck(kl_fn, params)


class _KLWrapper(torch.nn.Module):
    def __init__(self, m):
        super().__init__()
        self.m = m

    def forward(self):
        return self.m.kl()
