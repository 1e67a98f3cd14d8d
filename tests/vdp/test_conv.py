"""VDPConv2d against Monte Carlo (diagonal and spatial rules), twins, kernels."""

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, cov_zscores, mean_zscores, random_spd, sample_gaussian, var_zscores

from activeslam.vdp import Gaussian, VDPConv2d

N = 20_000


def _layer(gen, cin=2, cout=3, k=3, variance="unit", bias_variance=False, **kw):
    layer = VDPConv2d(cin, cout, k, variance=variance, bias_variance=bias_variance, **kw).double()
    with torch.no_grad():
        layer.rho.copy_(-1.5 + 0.3 * torch.randn(layer.rho.shape, generator=gen))
        if layer.bias_rho is not None:
            layer.bias_rho.fill_(-1.0)
    return layer


def _sample_weights(layer, gen):
    s = layer.weight_var()
    sw = s.view(-1, 1, 1, 1).expand_as(layer.weight) if layer.variance == "unit" else s
    w = layer.weight + sw.sqrt() * torch.randn((N, *layer.weight.shape), generator=gen).double()
    b = layer.bias.expand(N, -1)
    if layer.bias_rho is not None:
        b = (
            b
            + F.softplus(layer.bias_rho).sqrt() * torch.randn(N, b.shape[1], generator=gen).double()
        )
    return w, b


def _conv_samples(layer, x, w, b):
    """Per-sample conv of x (N, C, H, W) by w (N, Co, C, k, k): unfold + batched matmul."""
    n, c, h, wd = x.shape
    k, dil, st = layer.kernel_size, layer.dilation, layer.stride
    pad = layer.padding
    if pad == "same":
        pad = tuple(d * (kk - 1) // 2 for d, kk in zip(dil, k, strict=True))
    cols = F.unfold(x, k, dilation=dil, padding=pad, stride=st)  # (N, C*k*k, L)
    y = torch.matmul(w.reshape(n, w.shape[1], -1), cols) + b.unsqueeze(-1)
    ho = (h + 2 * pad[0] - dil[0] * (k[0] - 1) - 1) // st[0] + 1
    return y.reshape(n, w.shape[1], ho, -1)


@pytest.mark.parametrize(
    ("variance", "bias_variance", "kw"),
    [
        ("unit", False, {"padding": 1}),
        ("unit", True, {"padding": "same"}),
        ("unit", False, {"stride": 2}),
        ("unit", False, {"padding": 2, "dilation": 2}),
        ("weight", True, {"padding": 1}),
    ],
)
def test_diagonal_conv_variances_match_monte_carlo(gen, variance, bias_variance, kw):
    """Exact means and variances for an independent-pixel input (cross-pixel cov dropped)."""
    layer = _layer(gen, variance=variance, bias_variance=bias_variance, **kw)
    mu = torch.randn(2, 5, 5, generator=gen, dtype=torch.float64)
    v = 0.5 * torch.rand(2, 5, 5, generator=gen, dtype=torch.float64)
    w, b = _sample_weights(layer, gen)
    x = mu + v.sqrt() * torch.randn(N, 2, 5, 5, generator=gen, dtype=torch.float64)
    with torch.no_grad():
        out = layer(Gaussian(mu[None], var=v[None]))
        y = _conv_samples(layer, x, w, b)
    assert mean_zscores(y, out.mean[0]).max() < Z
    assert var_zscores(y, out.var[0]).max() < Z
    # the tolerance would catch a missing s * patchsum(mu^2 + v) term
    noise = out.var[0] - _conv_samples(layer, v[None], layer.weight[None] ** 2, 0 * b[:1])[0]
    assert var_zscores(y, out.var[0] - noise).max() > 10 * Z


def test_diagonal_conv_deterministic_input(gen):
    layer = _layer(gen, padding=1)
    mu = torch.randn(1, 2, 5, 5, generator=gen, dtype=torch.float64)
    w, b = _sample_weights(layer, gen)
    with torch.no_grad():
        out = layer(mu)
        y = _conv_samples(layer, mu.expand(N, -1, -1, -1), w, b)
    assert var_zscores(y, out.var[0]).max() < Z
    assert torch.allclose(out.var, layer(Gaussian(mu, var=torch.zeros_like(mu))).var)


@pytest.mark.parametrize("variance", ["unit", "weight"])
def test_spatial_conv_matches_monte_carlo(gen, variance):
    """Full HW x HW covariance per output channel, for channel-independent inputs."""
    layer = _layer(gen, variance=variance, padding=1, spatial=True)
    mu = torch.randn(2, 4, 4, generator=gen, dtype=torch.float64)
    cov = random_spd(2, 16, 16, gen=gen, scale=0.3)
    x = sample_gaussian(mu.reshape(2, 16), cov, N, gen).reshape(N, 2, 4, 4)
    w, b = _sample_weights(layer, gen)
    with torch.no_grad():
        out = layer(Gaussian(mu[None], cov=cov[None]))
        y = _conv_samples(layer, x, w, b).reshape(N, 3, 16)
    assert out.cov.shape == (1, 3, 16, 16)
    assert mean_zscores(y, out.mean[0].reshape(3, 16)).max() < Z
    assert cov_zscores(y, out.cov[0]).max() < Z


def test_spatial_and_diagonal_agree_on_variances(gen):
    spatial = _layer(gen, padding=1, spatial=True)
    diag = VDPConv2d(2, 3, 3, padding=1).double()
    diag.load_state_dict(spatial.state_dict())
    mu = torch.randn(2, 2, 4, 4, generator=gen, dtype=torch.float64)
    v = torch.rand(2, 2, 4, 4, generator=gen, dtype=torch.float64)
    a, b = spatial(Gaussian(mu, var=v)), diag(Gaussian(mu, var=v))
    assert torch.allclose(a.diag(), b.var)
    assert torch.allclose(a.mean, b.mean)
    # the convolution correlates neighbouring pixels: what the diagonal rule drops
    off = a.cov - torch.diag_embed(a.cov.diagonal(dim1=-2, dim2=-1))
    assert off.abs().max() > 0.1 * a.cov.diagonal(dim1=-2, dim2=-1).max()


@pytest.mark.parametrize("impl", ["grouped", "naive"])
def test_kernel_variants_agree(gen, impl):
    ref = _layer(gen, padding="same")
    alt = _layer(gen, padding="same")
    alt.load_state_dict(ref.state_dict())
    alt._impl = impl
    mu = torch.randn(2, 2, 6, 6, generator=gen, dtype=torch.float64)
    v = torch.rand(2, 2, 6, 6, generator=gen, dtype=torch.float64)
    a, b = ref(Gaussian(mu, var=v)), alt(Gaussian(mu, var=v))
    assert torch.allclose(a.mean, b.mean) and torch.allclose(a.var, b.var)


def test_sum_pool_fallback_for_even_kernel(gen):
    """Even 'same' kernels fall back to a ones-kernel conv for patchsum."""
    layer = _layer(gen, k=2, padding="same")
    assert layer._pool_pad is None
    mu = torch.randn(1, 2, 5, 5, generator=gen, dtype=torch.float64)
    v = torch.rand(1, 2, 5, 5, generator=gen, dtype=torch.float64)
    out = layer(Gaussian(mu, var=v))
    ref = layer._conv(v, layer.weight**2) + layer._conv(
        (mu**2 + v), torch.ones_like(layer.weight)
    ) * layer.weight_var().view(1, -1, 1, 1)
    assert torch.allclose(out.var, ref)


def test_deterministic_twin_is_f_conv2d(gen):
    bayes = VDPConv2d(2, 3, 3, padding="same")
    det = VDPConv2d(2, 3, 3, padding="same", deterministic=True)
    det.load_state_dict(bayes.state_dict(), strict=False)
    x = torch.randn(2, 2, 6, 6, generator=gen)
    out = det(Gaussian(x, var=torch.ones_like(x)))
    assert out.var is None and out.cov is None
    assert torch.equal(out.mean, F.conv2d(x, bayes.weight, bayes.bias, padding="same"))
    assert torch.equal(out.mean, bayes(x).mean)
