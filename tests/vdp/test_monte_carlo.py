"""activeslam.vdp.monte_carlo: Monte Carlo over weight samples against closed forms."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from activeslam.vdp import VDPLinear, mean_only, thesis_code_actor
from activeslam.vdp.monte_carlo import monte_carlo, sample_weights, sampled_forward, weight_std

from ._vdp_mc import Z, cov_zscores, mean_zscores

N = 10_000


def _layer(variance: str, bias_variance: bool, gen: torch.Generator) -> VDPLinear:
    layer = VDPLinear(5, 3, variance=variance, bias_variance=bias_variance, dtype=torch.float64)
    with torch.no_grad():
        layer.weight.copy_(torch.randn(3, 5, generator=gen, dtype=torch.float64))
        layer.bias.copy_(torch.randn(3, generator=gen, dtype=torch.float64))
        layer.rho.copy_(torch.randn(layer.rho.shape, generator=gen, dtype=torch.float64) - 1.0)
        if layer.bias_rho is not None:
            layer.bias_rho.copy_(torch.tensor([-2.0, -1.0, 0.0], dtype=torch.float64))
    return layer


def _closed_form(
    layer: VDPLinear, x: torch.Tensor, power: int = 1
) -> tuple[torch.Tensor, torch.Tensor]:
    """y = W x + b, W_jk ~ N(M_jk, S_jk) independent, fixed x: mean M x + b,
    Cov = diag(sum_k S_jk x_k^2 (+ s_b_j)), S = softplus(rho) (``power=2``: softplus(rho)
    misread as the standard deviation)."""
    s = F.softplus(layer.rho).detach() ** power
    S = s.view(-1, 1).expand_as(layer.weight) if layer.variance == "unit" else s
    var = (x * x) @ S.t()
    if layer.bias_rho is not None:
        var = var + F.softplus(layer.bias_rho).detach() ** power
    mean = x @ layer.weight.detach().t() + layer.bias.detach()
    return mean, torch.diag_embed(var)


@pytest.mark.parametrize(
    ("variance", "bias_variance"), [("unit", False), ("weight", False), ("unit", True)]
)
def test_single_linear_layer_matches_closed_form(variance, bias_variance):
    gen = torch.Generator().manual_seed(3)
    layer = _layer(variance, bias_variance, gen)
    x = torch.randn(2, 5, generator=gen, dtype=torch.float64)
    mean, cov = _closed_form(layer, x)

    with torch.no_grad():
        vdp = layer(x)
    torch.testing.assert_close(vdp.mean, mean, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(vdp.cov, cov, rtol=1e-12, atol=1e-12)

    samples = monte_carlo(layer, x, N, torch.Generator().manual_seed(4))
    assert samples.shape == (N, 2, 3)
    assert mean_zscores(samples, mean).max() < Z
    assert cov_zscores(samples, cov).max() < Z
    # the test has power: reading softplus(rho) as the standard deviation is rejected
    _, wrong = _closed_form(layer, x, power=2)
    assert cov_zscores(samples, wrong).max() > Z


def test_weight_std_is_sqrt_softplus_rho():
    layer = _layer("unit", False, torch.Generator().manual_seed(0))
    expected = F.softplus(layer.rho).sqrt().view(-1, 1).expand_as(layer.weight)
    torch.testing.assert_close(weight_std(layer).expand_as(layer.weight), expected)


def test_sampling_leaves_the_network_untouched_and_restores_modes():
    torch.manual_seed(0)
    net = thesis_code_actor()
    net.train()
    net[2].eval()
    before = {k: v.clone() for k, v in net.state_dict().items()}
    x = torch.rand(4, 1, 32, 32) * 3
    out = monte_carlo(net, x, 3, torch.Generator().manual_seed(1))
    assert out.shape == (3, 4, 3)
    assert torch.isfinite(out).all()
    for k, v in net.state_dict().items():
        assert torch.equal(v, before[k]), k
    assert net.training and not net[2].training and net[5].training
    # only variational weights are drawn (biases are point estimates here)
    names = set(sample_weights(net, torch.Generator().manual_seed(0)))
    assert names == {f"{i}.weight" for i in (0, 5, 8, 13, 16, 21, 24, 29, 32, 37, 41)}


def test_mean_weights_give_the_mean_path():
    torch.manual_seed(0)
    net = thesis_code_actor().eval()
    x = torch.rand(5, 1, 32, 32) * 3
    weights = {k: p.detach() for k, p in net.named_parameters() if k.endswith("weight")}
    with torch.no_grad(), mean_only():
        ref = net(x).mean
    torch.testing.assert_close(sampled_forward(net, weights, x), ref, rtol=0, atol=0)


def test_sampled_forward_is_the_same_function_fused_or_not():
    torch.manual_seed(0)
    net = thesis_code_actor().eval()
    x = torch.rand(3, 1, 32, 32) * 3
    w = sample_weights(net, torch.Generator().manual_seed(2))
    fused = sampled_forward(net, w, x)
    net.fuse = False
    torch.testing.assert_close(sampled_forward(net, w, x), fused)


def test_n_must_be_positive():
    with pytest.raises(ValueError, match="n must be"):
        monte_carlo(VDPLinear(2, 2), torch.zeros(1, 2), 0)
