"""VDPLinear against Monte Carlo (exact rule), deterministic twin, options."""

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, cov_zscores, mean_zscores, random_spd, sample_gaussian

from activeslam.vdp import Gaussian, VDPLinear

N = 100_000


def _layer(gen, variance="unit", bias_variance=False, **kw):
    layer = VDPLinear(4, 3, variance=variance, bias_variance=bias_variance, **kw).double()
    with torch.no_grad():
        layer.rho.copy_(-1.5 + 0.3 * torch.randn(layer.rho.shape, generator=gen))
        if layer.bias_rho is not None:
            layer.bias_rho.fill_(-1.0)
    return layer


def _mc(layer, mu, cov, gen):
    """Samples of W x + b with W, b ~ posterior and x ~ N(mu, cov): (N, B, out)."""
    s = layer.weight_var()
    sw = s.view(-1, 1).expand_as(layer.weight) if layer.variance == "unit" else s
    w = layer.weight + sw.sqrt() * torch.randn((N, *layer.weight.shape), generator=gen).double()
    b = layer.bias.expand(N, -1)
    if layer.bias_rho is not None:
        sb = F.softplus(layer.bias_rho)
        b = b + sb.sqrt() * torch.randn(N, 3, generator=gen, dtype=torch.float64)
    x = sample_gaussian(mu, cov, N, gen) if cov is not None else mu.expand(N, -1, -1)
    return torch.einsum("noi,nbi->nbo", w, x) + b.unsqueeze(1)


@pytest.mark.parametrize(
    ("variance", "bias_variance", "inp"),
    [
        ("unit", False, "full"),
        ("weight", True, "full"),
        ("unit", True, "diag"),
        ("unit", False, "det"),
    ],
)
def test_linear_matches_monte_carlo(gen, variance, bias_variance, inp):
    layer = _layer(gen, variance, bias_variance)
    mu = torch.randn(2, 4, generator=gen, dtype=torch.float64)
    cov = random_spd(2, 4, 4, gen=gen, scale=0.5)
    if inp == "diag":
        cov = torch.diag_embed(cov.diagonal(dim1=-2, dim2=-1))
        x = Gaussian(mu, var=cov.diagonal(dim1=-2, dim2=-1))
    elif inp == "full":
        x = Gaussian(mu, cov=cov)
    else:
        cov, x = None, Gaussian(mu)
    with torch.no_grad():
        out = layer(x)
        y = _mc(layer, mu, cov, gen)
    assert out.cov.shape == (2, 3, 3)
    assert mean_zscores(y, out.mean).max() < Z
    assert cov_zscores(y, out.cov).max() < Z


def test_monte_carlo_check_rejects_missing_weight_noise(gen):
    """The tolerance is tight enough to see the s (tr Sigma + mu^T mu) term."""
    layer = _layer(gen)
    mu = torch.randn(2, 4, generator=gen, dtype=torch.float64)
    cov = random_spd(2, 4, 4, gen=gen, scale=0.5)
    with torch.no_grad():
        y = _mc(layer, mu, cov, gen)
        wrong = layer.weight @ cov @ layer.weight.t()  # weight-noise term dropped
    assert cov_zscores(y, wrong).max() > 10 * Z


def test_diagonal_output_is_diag_of_full(gen):
    full = _layer(gen, "weight")
    diag = VDPLinear(4, 3, variance="weight", full_cov=False).double()
    diag.load_state_dict(full.state_dict())
    mu = torch.randn(5, 4, generator=gen, dtype=torch.float64)
    cov = random_spd(5, 4, 4, gen=gen)
    for x in (
        Gaussian(mu, cov=cov),
        Gaussian(mu, var=cov.diagonal(dim1=-2, dim2=-1)),
        Gaussian(mu),
    ):
        a, b = full(x), diag(x)
        assert torch.allclose(b.var, a.cov.diagonal(dim1=-2, dim2=-1))
        assert torch.allclose(a.mean, b.mean)


def test_diagonal_input_equals_diag_embed(gen):
    layer = _layer(gen)
    mu = torch.randn(5, 4, generator=gen, dtype=torch.float64)
    v = torch.rand(5, 4, generator=gen, dtype=torch.float64)
    a = layer(Gaussian(mu, var=v))
    b = layer(Gaussian(mu, cov=torch.diag_embed(v)))
    assert torch.allclose(a.cov, b.cov)


def test_deterministic_twin_is_f_linear(gen):
    bayes = VDPLinear(4, 3)
    det = VDPLinear(4, 3, deterministic=True)
    det.load_state_dict(bayes.state_dict(), strict=False)
    x = torch.randn(7, 4, generator=gen)
    out = det(Gaussian(x, var=torch.ones_like(x)))
    assert out.var is None and out.cov is None
    assert torch.equal(out.mean, F.linear(x, bayes.weight, bayes.bias))
    assert [n for n, _ in det.named_parameters()] == ["weight", "bias"]
    assert det.kl().item() == 0.0


def test_posterior_initialisation():
    layer = VDPLinear(10, 4)
    assert torch.allclose(layer.weight_var(), torch.full((4,), 1.0e-3), rtol=1e-2)
    bound = 1.0 / 10**0.5  # nn.Linear's default init: U(-1/sqrt(in), 1/sqrt(in))
    assert layer.weight.abs().max() <= bound and layer.bias.abs().max() <= bound
    assert VDPLinear(10, 4, variance="weight").rho.shape == (4, 10)
    with pytest.raises(ValueError):
        VDPLinear(10, 4, variance="kernel")
