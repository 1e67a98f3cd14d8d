"""KL (closed form vs Monte Carlo), Gaussian NLL, ELBO helpers, reductions."""

import math

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, random_spd

from activeslam.vdp import (
    Gaussian,
    VDPConv2d,
    VDPFlatten,
    VDPLinear,
    VDPSequential,
    elbo,
    elbo_loss,
    gaussian_nll,
    kl_divergence,
)


def _mc_kl(layer, gen, n=200_000):
    """Mean and SE of log q(w) - log p(w) over w ~ q."""
    sp2 = layer.prior_var
    params = [(layer.weight, layer.weight_var())]
    if layer.bias_rho is not None:
        params.append((layer.bias, F.softplus(layer.bias_rho)))
    total = torch.zeros(n, dtype=torch.float64)
    for m, s in params:
        s = s.view(-1, *([1] * (m.dim() - 1))).expand_as(m) if s.shape != m.shape else s
        eps = torch.randn((n, *m.shape), generator=gen, dtype=torch.float64)
        w = m + s.sqrt() * eps
        logq = (-0.5 * eps**2 - 0.5 * torch.log(2 * math.pi * s)).flatten(1).sum(1)
        logp = (-0.5 * w**2 / sp2 - 0.5 * math.log(2 * math.pi * sp2)).flatten(1).sum(1)
        total += logq - logp
    return total.mean(), total.std() / n**0.5


@pytest.mark.parametrize(
    ("cls", "kw"),
    [
        (VDPLinear, {"variance": "unit"}),
        (VDPLinear, {"variance": "weight", "bias_variance": True}),
        (VDPConv2d, {"variance": "unit", "kernel_size": 2}),
    ],
)
def test_closed_form_kl_equals_monte_carlo(gen, cls, kw):
    layer = cls(3, 2, prior_var=0.5, **kw).double()
    with torch.no_grad():
        layer.rho.copy_(-1.0 + 0.5 * torch.randn(layer.rho.shape, generator=gen))
        if layer.bias_rho is not None:
            layer.bias_rho.fill_(-2.0)
    mc, se = _mc_kl(layer, gen)
    kl = layer.kl()
    assert abs(kl.item() - mc.item()) < Z * se.item()
    assert kl.item() > 0


def test_kl_formula_per_unit():
    """0.5 (d s / sp2 + |M|^2 / sp2 - d + d ln(sp2 / s)) per unit (docs/design.md, "VDP
    formulas")."""
    layer = VDPLinear(4, 2, prior_var=2.0).double()
    s = layer.weight_var()
    m2 = layer.weight.pow(2).sum(1)
    d, sp2 = 4, 2.0
    ref = 0.5 * (d * s / sp2 + m2 / sp2 - d + d * torch.log(sp2 / s))
    assert torch.allclose(layer.kl(), ref.sum())


def test_kl_divergence_sums_submodules_and_ignores_deterministic():
    net = VDPSequential(VDPLinear(3, 4), VDPLinear(4, 2), VDPLinear(2, 2, deterministic=True))
    assert torch.allclose(kl_divergence(net), net[0].kl() + net[1].kl())
    assert torch.allclose(net.kl(), kl_divergence(net))
    assert kl_divergence(torch.nn.Linear(2, 2)).item() == 0.0


def test_nll_matches_multivariate_normal(gen):
    mu = torch.randn(5, 3, generator=gen, dtype=torch.float64)
    cov = random_spd(5, 3, 3, gen=gen)
    y = torch.randn(5, 3, generator=gen, dtype=torch.float64)
    eps = 1e-3
    mvn = torch.distributions.MultivariateNormal(mu, cov + eps * torch.eye(3, dtype=torch.float64))
    ref = -mvn.log_prob(y) - 1.5 * math.log(
        2 * math.pi
    )  # no 2 pi term (docs/design.md, "VDP formulas")
    pred = Gaussian(mu, cov=cov)
    assert torch.allclose(gaussian_nll(pred, y, reduction="none"), ref)
    assert torch.allclose(gaussian_nll(pred, y), ref.mean())
    assert torch.allclose(gaussian_nll(pred, y, reduction="sum"), ref.sum())
    v = cov.diagonal(dim1=-2, dim2=-1)
    assert torch.allclose(
        gaussian_nll(Gaussian(mu, var=v), y), gaussian_nll(Gaussian(mu, cov=torch.diag_embed(v)), y)
    )
    with pytest.raises(ValueError):
        gaussian_nll(pred, y, reduction="avg")


def test_nll_handles_singular_softmax_covariance(gen):
    """Softmax covariances are singular (rows sum to 0): eps I keeps Cholesky defined."""
    p = torch.softmax(torch.randn(4, 3, generator=gen), -1)
    jac = torch.diag_embed(p) - p.unsqueeze(-1) * p.unsqueeze(-2)
    cov = jac @ jac
    nll = gaussian_nll(Gaussian(p, cov=cov), F.one_hot(torch.tensor([0, 1, 2, 0]), 3).float())
    assert torch.isfinite(nll)


def test_elbo_helpers(gen):
    net = VDPSequential(VDPLinear(3, 2))
    x = torch.randn(4, 3, generator=gen)
    y = torch.randn(4, 2, generator=gen)
    out = net(x)
    loss = elbo_loss(out, y, net, kl_weight=1e-3)
    assert torch.allclose(loss, gaussian_nll(out, y) + 1e-3 * kl_divergence(net))
    assert torch.allclose(elbo(out, y, net, kl_weight=1e-3), -loss)


def test_kl_divergence_of_the_thesis_actor_is_the_closed_form_sum(gen):
    """The thesis actor's KL (all "unit" layers) against the per-unit formula written out
    here, and its gradients against their closed forms: dKL/dM = M / sp2 and
    dKL/drho_j = 0.5 d (1 / sp2 - 1 / s_j) sigmoid(rho_j) (float64)."""
    from activeslam.vdp import thesis_code_actor

    torch.manual_seed(0)
    net = thesis_code_actor().double()
    with torch.no_grad():
        for n, p in net.named_parameters():
            if n.endswith("rho"):
                p.copy_(-5.0 + 2.0 * torch.randn(p.shape, generator=gen, dtype=p.dtype))
    layers = [m for m in net.modules() if hasattr(m, "rho")]
    assert len(layers) == 11 and all(m.variance == "unit" for m in layers)
    ref = 0.0
    for m in layers:
        d, sp2, s = m.weight[0].numel(), m.prior_var, F.softplus(m.rho.detach())
        m2 = m.weight.detach().flatten(1).pow(2).sum(1)
        ref += (0.5 * (d * s / sp2 + m2 / sp2 - d + d * torch.log(sp2 / s))).sum().item()
    kl = kl_divergence(net)
    assert kl.dtype == torch.float64
    assert math.isclose(kl.item(), ref, rel_tol=1e-12)
    kl.backward()
    for m in layers:
        d, sp2, rho = m.weight[0].numel(), m.prior_var, m.rho.detach()
        torch.testing.assert_close(m.weight.grad, m.weight.detach() / sp2, rtol=1e-12, atol=0.0)
        drho = 0.5 * d * (1.0 / sp2 - 1.0 / F.softplus(rho)) * torch.sigmoid(rho)
        torch.testing.assert_close(m.rho.grad, drho, rtol=1e-10, atol=0.0)
    # float32, the training dtype, and layers of two dtypes (summed in float64)
    net32 = thesis_code_actor()
    ref32 = sum(m.kl().double() for m in net32.modules() if hasattr(m, "rho"))
    torch.testing.assert_close(kl_divergence(net32).double(), ref32, rtol=1e-5, atol=0.0)
    mixed = VDPSequential(VDPLinear(3, 2), VDPLinear(2, 2).double())
    total = kl_divergence(mixed)
    assert total.dtype == torch.float64
    torch.testing.assert_close(total, mixed[0].kl().double() + mixed[1].kl())


def test_kl_divergence_gradcheck_and_second_derivatives(gen):
    """gradcheck and gradgradcheck (float64) of kl_divergence over a conv and a linear layer
    with different unit dimensions and a prior variance != 1; the second derivatives are
    right, not only self-consistent: d2 KL / dM2 = I / sp2 (the Hessian-vector product in a
    weight is v / sp2) and d2 KL / drho2 from the closed form of 0.5 d (s / sp2 - ln s)."""
    from torch.func import functional_call

    net = VDPSequential(
        VDPConv2d(2, 3, 3, prior_var=1.5), VDPFlatten(), VDPLinear(4, 2, prior_var=1.5)
    ).double()
    with torch.no_grad():
        for m in (net[0], net[2]):
            m.rho.copy_(-2.0 + torch.randn(m.rho.shape, generator=gen, dtype=torch.float64))
    params = tuple(p.detach().clone().requires_grad_(True) for p in net.parameters())

    class _KL(torch.nn.Module):  # functional_call needs a forward: the KL of ``net``
        def __init__(self):
            super().__init__()
            self.net = net

        def forward(self):
            return kl_divergence(self.net)

    wrapper = _KL()
    names = [f"net.{n}" for n, _ in net.named_parameters()]

    def kl_fn(*ps):
        return functional_call(wrapper, dict(zip(names, ps, strict=True)), ())

    assert torch.autograd.gradcheck(kl_fn, params)
    assert torch.autograd.gradgradcheck(kl_fn, params)
    by_name = dict(zip(names, params, strict=True))
    w, rho = by_name["net.2.weight"], by_name["net.0.rho"]
    g = torch.autograd.grad(kl_fn(*params), (w, rho), create_graph=True)
    v = torch.randn(w.shape, generator=gen, dtype=torch.float64)
    (hv,) = torch.autograd.grad((g[0] * v).sum(), w, retain_graph=True)
    torch.testing.assert_close(hv, v / 1.5)
    (h_rho,) = torch.autograd.grad(g[1].sum(), rho)
    d0 = float(net[0].weight.shape[1:].numel())
    r = rho.detach()
    s, sig = F.softplus(r), torch.sigmoid(r)
    # d/drho of 0.5 d (1/sp2 - 1/s) sigmoid(rho), with ds/drho = sigmoid, dsigmoid = sig (1 - sig)
    ref = 0.5 * d0 * (sig * sig / (s * s) + (1.0 / 1.5 - 1.0 / s) * sig * (1.0 - sig))
    torch.testing.assert_close(h_rho, ref)


def test_cholesky_with_jitter_raises_the_jitter_only_where_needed():
    """A covariance that rounding left slightly indefinite (eigenvalue -2e-3 < -eps) is
    factored with a tenfold jitter; a positive definite one exactly as before; a strongly
    indefinite one still raises (the trial should fail, not learn from a made-up loss)."""
    from activeslam.vdp.losses import JITTER_TRIES, cholesky_with_jitter

    q, _ = torch.linalg.qr(torch.randn(3, 3, generator=torch.Generator().manual_seed(0)))
    good = q @ torch.diag(torch.tensor([1.0, 0.5, 0.1])) @ q.T
    near = q @ torch.diag(torch.tensor([1.0, 0.5, -2e-3])) @ q.T
    chol = cholesky_with_jitter(torch.stack([good, near]), 1e-3)
    eye = torch.eye(3)
    assert torch.equal(chol[0], torch.linalg.cholesky(good + 1e-3 * eye))
    torch.testing.assert_close(chol[1], torch.linalg.cholesky(near + 1e-2 * eye))
    largest = f"jitter {10.0 ** (JITTER_TRIES - 1) * 1e-3:g}$"  # the last one tried
    with pytest.raises(torch.linalg.LinAlgError, match="1 matrices.*" + largest):
        far = q @ torch.diag(torch.tensor([1.0, 0.5, -(10.0 ** (JITTER_TRIES - 1))])) @ q.T
        cholesky_with_jitter(torch.stack([good, far]), 1e-3)
    with pytest.raises(torch.linalg.LinAlgError, match="holds NaN or inf"):
        cholesky_with_jitter(torch.stack([good, torch.full((3, 3), float("nan"))]), 1e-3)


def test_nll_of_a_slightly_indefinite_covariance_is_finite_with_gradients():
    q, _ = torch.linalg.qr(torch.randn(3, 3, generator=torch.Generator().manual_seed(1)))
    cov = (q @ torch.diag(torch.tensor([0.3, 0.2, -5e-3])) @ q.T).requires_grad_()
    mean = torch.tensor([[0.2, 0.5, 0.3]], requires_grad=True)
    nll = gaussian_nll(Gaussian(mean, cov=cov.unsqueeze(0)), torch.tensor([[0.0, 1.0, 0.0]]))
    nll.backward()
    assert (
        torch.isfinite(nll) and torch.isfinite(cov.grad).all() and torch.isfinite(mean.grad).all()
    )


def test_cholesky_with_jitter_scales_the_jitter_with_a_large_singular_covariance():
    """A softmax output's covariance J S J^T is singular (its rows sum to zero); at a 1e6
    scale float32 rounds that zero eigenvalue to about -0.1, far beyond 1000 * eps. The
    jitter then rises to the rounding scale, and the factor matches float64's of the same
    jittered matrix."""
    from activeslam.vdp.losses import cholesky_with_jitter

    g = torch.Generator().manual_seed(3)
    p = torch.softmax(torch.randn(64, 3, generator=g, dtype=torch.float64), -1)
    jac = torch.diag_embed(p) - p.unsqueeze(-1) * p.unsqueeze(-2)
    logits_cov = 1e8 * torch.eye(3, dtype=torch.float64) * torch.rand(64, 1, 1, generator=g)
    cov = (jac @ logits_cov @ jac.mT).float()
    # the former rule's largest jitter, 1000 * eps, leaves these indefinite
    assert int(torch.linalg.cholesky_ex(cov + 0.1 * torch.eye(3))[1].ne(0).sum()) > 0
    chol = cholesky_with_jitter(cov, 1e-4)
    rebuilt = chol.double() @ chol.double().mT
    scale = cov.double().diagonal(dim1=-2, dim2=-1).amax(-1)[:, None, None]
    assert float(((rebuilt - cov.double()).abs() / scale).max()) < 1e-4
