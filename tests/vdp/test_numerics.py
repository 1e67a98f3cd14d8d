"""Output covariances stay symmetric, PSD and finite for large inputs and variances."""

import pytest
import torch

from activeslam.vdp import Gaussian, VDPConv2d, VDPLinear, VDPSoftmax, thesis_code_actor


def _assert_psd(cov, rtol=1e-5):
    assert torch.all(torch.isfinite(cov))
    assert torch.equal(cov, cov.transpose(-1, -2))
    eig = torch.linalg.eigvalsh(cov.double())
    scale = eig.abs().amax(-1, keepdim=True).clamp_min(1e-30)
    assert torch.all(eig >= -rtol * scale)


@pytest.mark.parametrize("train", [True, False])
@pytest.mark.parametrize(("x_scale", "rho"), [(1.0, -6.9), (1e3, -6.9), (1e3, 3.0), (1e5, 0.0)])
def test_actor_output_psd_and_finite(gen, train, x_scale, rho):
    net = thesis_code_actor(rho_init=rho).train(train)
    x = x_scale * torch.rand(4, 1, 32, 32, generator=gen)
    with torch.no_grad():
        out = net(x)
    assert torch.all(torch.isfinite(out.mean))
    assert torch.allclose(out.mean.sum(-1), torch.ones(4), atol=1e-5)
    _assert_psd(out.cov)


def test_linear_and_softmax_with_huge_moments(gen):
    lin = VDPLinear(6, 4, rho_init=5.0)
    mu = 1e4 * torch.randn(3, 6, generator=gen)
    a = torch.randn(3, 6, 6, generator=gen)
    cov = 1e6 * (a @ a.mT)
    out = lin(Gaussian(mu, cov=cov))
    _assert_psd(out.cov)
    sm = VDPSoftmax()(out)  # saturated softmax: p ~ one-hot, J ~ 0
    _assert_psd(sm.cov)
    assert torch.all(torch.isfinite(sm.mean))


def test_conv_variances_nonnegative_for_large_inputs(gen):
    conv = VDPConv2d(2, 3, 3, padding=1, rho_init=4.0)
    mu = 1e6 * torch.randn(1, 2, 6, 6, generator=gen)
    v = 1e8 * torch.rand(1, 2, 6, 6, generator=gen)
    out = conv(Gaussian(mu, var=v))
    assert torch.all(torch.isfinite(out.var)) and torch.all(out.var >= 0)
    sp = VDPConv2d(2, 3, 3, padding=1, rho_init=4.0, spatial=True)
    sp.load_state_dict(conv.state_dict())
    _assert_psd(sp(Gaussian(mu, var=v)).cov, rtol=1e-4)
