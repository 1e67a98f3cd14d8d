"""Activations: the Taylor rule (eq 3.5) as written, its small-variance limit, exact ReLU."""

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, mean_zscores, random_spd, var_zscores

from activeslam.vdp import (
    VDPELU,
    Gaussian,
    VDPActivation,
    VDPExactReLU,
    VDPReLU,
    VDPSigmoid,
    VDPTanh,
)

N = 100_000
CASES = [
    (VDPReLU, torch.relu, lambda m: (m > 0).double()),
    (VDPELU, F.elu, lambda m: torch.where(m > 0, torch.ones_like(m), torch.exp(m))),
    (VDPTanh, torch.tanh, lambda m: 1 - torch.tanh(m) ** 2),
    (VDPSigmoid, torch.sigmoid, lambda m: torch.sigmoid(m) * (1 - torch.sigmoid(m))),
]


@pytest.mark.parametrize(("cls", "fn", "deriv"), CASES)
def test_taylor_rule_diag_and_full(gen, cls, fn, deriv):
    mu = torch.randn(3, 5, generator=gen, dtype=torch.float64)
    cov = random_spd(3, 5, 5, gen=gen)
    g = deriv(mu)
    out = cls()(Gaussian(mu, cov=cov))
    assert torch.allclose(out.mean, fn(mu))
    assert torch.allclose(out.cov, cov * g.unsqueeze(-1) * g.unsqueeze(-2))
    v = cov.diagonal(dim1=-2, dim2=-1)
    assert torch.allclose(cls()(Gaussian(mu, var=v)).var, v * g * g)
    assert cls()(mu).is_deterministic


@pytest.mark.parametrize(("cls", "fn", "deriv"), CASES[1:])
def test_taylor_converges_to_monte_carlo_for_small_variance(gen, cls, fn, deriv):
    """Relative variance error is O(v): small at v = 1e-4, clearly visible at v = 1."""
    mu = torch.linspace(-2, 2, 9, dtype=torch.float64) + 0.05
    errs = []
    for var in (1e-4, 1.0):
        v = torch.full_like(mu, var)
        out = cls()(Gaussian(mu, var=v))
        y = fn(mu + v.sqrt() * torch.randn(N, 9, generator=gen, dtype=torch.float64))
        errs.append(((out.var - y.var(0)).abs() / y.var(0)).max().item())
    assert errs[0] < 0.02
    assert errs[1] > 0.1


# torch.func.jvp scripts a helper inside PyTorch, which warns that TorchScript is deprecated
@pytest.mark.filterwarnings(r"ignore:`torch\.jit\.script` is deprecated:DeprecationWarning")
def test_generic_activation_matches_named_ones(gen):
    mu = torch.randn(4, 6, generator=gen, dtype=torch.float64)
    v = torch.rand(4, 6, generator=gen, dtype=torch.float64)
    for named, fn in ((VDPTanh(), torch.tanh), (VDPELU(), F.elu), (VDPSigmoid(), torch.sigmoid)):
        a, b = VDPActivation(fn)(Gaussian(mu, var=v)), named(Gaussian(mu, var=v))
        assert torch.allclose(a.mean, b.mean) and torch.allclose(a.var, b.var)


def test_elu_fast_path_matches_autograd_path(gen):
    mu = torch.randn(4, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    v = torch.rand(4, 6, generator=gen, dtype=torch.float64, requires_grad=True)
    slow = VDPELU()
    slow.fast_path = False
    grads = []
    for layer in (VDPELU(), slow):
        out = layer(Gaussian(mu, var=v))
        (out.mean.sin().sum() + out.var.cos().sum()).backward()
        grads.append((out.mean.detach(), out.var.detach(), mu.grad.clone(), v.grad.clone()))
        mu.grad = v.grad = None
    for a, b in zip(*grads, strict=True):
        assert torch.allclose(a, b)


def test_elu_general_alpha(gen):
    mu = torch.randn(50, generator=gen, dtype=torch.float64)
    v = torch.rand(50, generator=gen, dtype=torch.float64)
    out = VDPELU(alpha=0.5)(Gaussian(mu, var=v))
    g = torch.where(mu > 0, torch.ones_like(mu), 0.5 * torch.exp(mu))
    assert torch.allclose(out.var, v * g * g)


@pytest.mark.parametrize("var", [1e-3, 0.3, 4.0])
def test_exact_relu_matches_monte_carlo(gen, var):
    mu = torch.linspace(-3, 3, 25, dtype=torch.float64)
    v = torch.full_like(mu, var)
    out = VDPExactReLU()(Gaussian(mu, var=v))
    y = torch.relu(mu + v.sqrt() * torch.randn(N, 25, generator=gen, dtype=torch.float64))
    assert mean_zscores(y, out.mean).max() < Z
    assert var_zscores(y, out.var).max() < Z
    if var == 4.0:  # the Taylor rule is measurably wrong here
        taylor = VDPReLU()(Gaussian(mu, var=v))
        assert mean_zscores(y, taylor.mean).max() > 10 * Z


def test_exact_relu_limits_and_full_cov(gen):
    mu = torch.tensor([-50.0, -1.0, 0.0, 1.0, 50.0], dtype=torch.float64)
    tiny = VDPExactReLU()(Gaussian(mu, var=torch.full_like(mu, 1e-10)))
    assert torch.allclose(tiny.mean, torch.relu(mu), atol=1e-4)
    assert torch.all(tiny.var >= 0) and torch.all(torch.isfinite(tiny.var))
    big = VDPExactReLU()(Gaussian(mu * 1e3, var=torch.full_like(mu, 1e-2)))
    assert torch.allclose(big.var[-1], torch.tensor(1e-2, dtype=torch.float64))  # no cancellation
    cov = random_spd(5, 5, gen=gen)
    full = VDPExactReLU()(Gaussian(mu, cov=cov))
    diag = VDPExactReLU()(Gaussian(mu, var=cov.diagonal()))
    assert torch.allclose(full.cov.diagonal(), diag.var)
    phi = 0.5 * torch.erfc(-mu / cov.diagonal().sqrt() / 2**0.5)
    off = cov * phi[:, None] * phi[None, :]
    mask = ~torch.eye(5, dtype=torch.bool)
    assert torch.allclose(full.cov[mask], off[mask])
