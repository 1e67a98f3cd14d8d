"""KL (closed form vs Monte Carlo), Gaussian NLL, ELBO helpers, reductions."""

import math

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, random_spd

from activeslam.vdp import (
    Gaussian,
    VDPConv2d,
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
    """0.5 (d s / sp2 + |M|^2 / sp2 - d + d ln(sp2 / s)) per unit (DESIGN.md)."""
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
    ref = -mvn.log_prob(y) - 1.5 * math.log(2 * math.pi)  # DESIGN.md's NLL has no 2 pi term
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


def test_kl_divergence_fused_unit_path_is_the_per_layer_sum(gen):
    """The thesis actor's layers go through unit_kl_total (one fused op): the same value
    and gradients as summing each layer's kl() through autograd, to float64 rounding;
    mixed layers fall back to the per-layer path."""
    from activeslam.vdp import thesis_code_actor
    from activeslam.vdp.posterior import unit_kl_total

    torch.manual_seed(0)
    net = thesis_code_actor().double()
    with torch.no_grad():
        for n, p in net.named_parameters():
            if n.endswith("rho"):
                p.copy_(-5.0 + 2.0 * torch.randn(p.shape, generator=gen, dtype=p.dtype))
    layers = [m for m in net.modules() if hasattr(m, "rho")]
    fast = unit_kl_total(layers)
    assert fast is not None and fast.grad_fn is not None
    ref = torch.stack([m.kl() for m in layers]).sum()
    torch.testing.assert_close(fast, ref, rtol=1e-12, atol=0.0)
    params = list(net.parameters())
    g_fast = torch.autograd.grad(fast, params, allow_unused=True)
    g_ref = torch.autograd.grad(ref, params, allow_unused=True)
    for a, b in zip(g_fast, g_ref, strict=True):
        assert (a is None) == (b is None)
        if a is not None:
            torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-15)
    # float32, the training dtype: the same value to float32 rounding
    net32 = thesis_code_actor()
    layers32 = [m for m in net32.modules() if hasattr(m, "rho")]
    ref32 = torch.stack([m.kl() for m in layers32]).sum()
    torch.testing.assert_close(kl_divergence(net32), ref32, rtol=1e-5, atol=0.0)
    mixed = [VDPLinear(3, 2), VDPLinear(2, 2, variance="weight")]
    assert unit_kl_total(mixed) is None
    assert unit_kl_total([VDPLinear(3, 2, bias_variance=True)]) is None
    assert unit_kl_total([VDPLinear(3, 2, prior_var=1.0), VDPLinear(2, 2, prior_var=2.0)]) is None
    mixed_dtype = [VDPLinear(3, 2), VDPLinear(2, 2).double()]
    assert unit_kl_total(mixed_dtype) is None
    torch.testing.assert_close(
        kl_divergence(VDPSequential(*mixed_dtype)),
        mixed_dtype[0].kl().double() + mixed_dtype[1].kl(),
    )


def test_fused_unit_kl_gradcheck_and_double_backward(gen):
    """gradcheck and gradgradcheck (float64) of the fused KL's hand-written backward, over
    a conv and a linear layer with different unit dimensions and a prior variance != 1."""
    from activeslam.vdp.posterior import _UnitKL

    layers = [
        VDPConv2d(2, 3, 3, prior_var=1.5).double(),
        VDPLinear(4, 2, prior_var=1.5).double(),
    ]
    with torch.no_grad():
        for m in layers:
            m.rho.copy_(-2.0 + torch.randn(m.rho.shape, generator=gen, dtype=torch.float64))
    dims = tuple(float(m.weight.shape[1:].numel()) for m in layers)
    tensors = (*(m.weight for m in layers), *(m.rho for m in layers))

    def fused(*t):
        return _UnitKL.apply(1.5, dims, *t)

    assert torch.autograd.gradcheck(fused, tensors)
    assert torch.autograd.gradgradcheck(fused, tensors)
    # create_graph (the per-weight branch of the backward): the same gradients as autograd
    # through kl(), and second derivatives that are right, not only self-consistent:
    # d2 KL / dM2 = I / sp2, so the Hessian-vector product in a weight is v / sp2
    ref = layers[0].kl() + layers[1].kl()
    g_ref = torch.autograd.grad(ref, tensors)
    g = torch.autograd.grad(fused(*tensors), tensors, create_graph=True)
    for a, b in zip(g, g_ref, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-12, atol=1e-15)
    v = torch.randn(layers[1].weight.shape, generator=gen, dtype=torch.float64)
    (hv,) = torch.autograd.grad((g[1] * v).sum(), layers[1].weight)
    torch.testing.assert_close(hv, v / 1.5)
    hr = torch.autograd.grad(g[2].sum(), layers[0].rho)[0]
    ref_rho = layers[0].rho.detach().requires_grad_(True)
    sl = torch.nn.functional.softplus(ref_rho)
    d0 = float(layers[0].weight.shape[1:].numel())
    g_rho = torch.autograd.grad(
        0.5 * d0 * (sl / 1.5 - torch.log(sl)).sum(), ref_rho, create_graph=True
    )
    torch.testing.assert_close(hr, torch.autograd.grad(g_rho[0].sum(), ref_rho)[0])
    # with a frozen weight, then a frozen rho, the gradients of the other inputs are the same
    layers[0].weight.requires_grad_(False)
    kl = fused(*tensors)
    g = torch.autograd.grad(kl, [layers[1].weight, layers[0].rho])
    torch.testing.assert_close(g[0], layers[1].weight / 1.5)
    torch.testing.assert_close(g[1], g_ref[2])
    layers[0].weight.requires_grad_(True)
    layers[1].rho.requires_grad_(False)
    g = torch.autograd.grad(fused(*tensors), [layers[0].weight, layers[0].rho])
    torch.testing.assert_close(g[0], g_ref[0])
    torch.testing.assert_close(g[1], g_ref[2])
