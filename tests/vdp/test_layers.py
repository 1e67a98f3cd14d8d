"""Max-pool, flatten, batch-norm, dropout, softmax, container."""

import pytest
import torch
import torch.nn.functional as F
from _vdp_mc import Z, cov_zscores, mean_zscores, random_spd, sample_gaussian

from activeslam.vdp import (
    Gaussian,
    VDPBatchNorm2d,
    VDPConv2d,
    VDPDropout,
    VDPFlatten,
    VDPLinear,
    VDPMaxPool2d,
    VDPSequential,
    VDPSoftmax,
)


def test_maxpool_gathers_at_argmax(gen):
    mu = torch.randn(2, 3, 4, 4, generator=gen, dtype=torch.float64)
    v = torch.rand(2, 3, 4, 4, generator=gen, dtype=torch.float64)
    out = VDPMaxPool2d(2)(Gaussian(mu, var=v))
    pooled, idx = F.max_pool2d(mu, 2, return_indices=True)
    assert torch.equal(out.mean, pooled)
    assert torch.equal(out.var, v.flatten(2).gather(2, idx.flatten(2)).view_as(pooled))
    cov = random_spd(2, 3, 16, 16, gen=gen)
    outc = VDPMaxPool2d(2)(Gaussian(mu, cov=cov))
    i = idx.flatten(2)
    for b in range(2):
        for c in range(3):
            ref = cov[b, c][i[b, c]][:, i[b, c]]
            assert torch.equal(outc.cov[b, c], ref)
    assert VDPMaxPool2d(2)(mu).is_deterministic


def test_flatten(gen):
    mu = torch.randn(2, 3, 2, 2, generator=gen)
    v = torch.rand(2, 3, 2, 2, generator=gen)
    full = VDPFlatten()(Gaussian(mu, var=v))
    assert torch.equal(full.mean, mu.flatten(1))
    assert torch.equal(full.cov, torch.diag_embed(v.flatten(1)))
    diag = VDPFlatten(full=False)(Gaussian(mu, var=v))
    assert torch.equal(diag.var, v.flatten(1))


@pytest.mark.parametrize("var_scale", ["running", "batch"])
def test_batchnorm(gen, var_scale):
    bn = VDPBatchNorm2d(3, var_scale=var_scale).double()
    ref = torch.nn.BatchNorm2d(3).double()
    with torch.no_grad():
        for m in (bn, ref):
            m.weight.copy_(torch.tensor([0.5, -2.0, 1.5]))
            m.running_var.copy_(torch.tensor([0.3, 2.0, 1.0]))
    mu = torch.randn(4, 3, 5, 5, generator=gen, dtype=torch.float64)
    v = torch.rand(4, 3, 5, 5, generator=gen, dtype=torch.float64)
    rv = bn.running_var.clone()
    out = bn(Gaussian(mu, var=v))
    assert torch.allclose(out.mean, ref(mu))
    assert torch.allclose(bn.running_var, ref.running_var)  # running stats updated as usual
    denom = rv if var_scale == "running" else mu.var(dim=(0, 2, 3), unbiased=False)
    a2 = bn.weight**2 / (denom + bn.eps)
    assert torch.allclose(out.var, v * a2.view(1, -1, 1, 1))
    bn.eval()
    ref.eval()
    out = bn(Gaussian(mu, var=v))
    assert torch.allclose(out.mean, ref(mu))
    a2 = bn.weight**2 / (bn.running_var + bn.eps)
    assert torch.allclose(out.var, v * a2.view(1, -1, 1, 1))


def test_dropout_shares_mask_and_is_identity_in_eval(gen):
    mu = torch.randn(2, 3, 4, 4, generator=gen) + 5.0
    v = torch.rand(2, 3, 4, 4, generator=gen) + 0.5
    drop = VDPDropout(0.25, generator=torch.Generator().manual_seed(7))
    out = drop(Gaussian(mu, var=v))
    m = (out.mean / mu).round()  # 0 or 1 (the layer scales by 1 / 0.75)
    assert set(m.unique().tolist()) <= {0.0, 1.0}
    assert torch.allclose(out.mean, mu * m / 0.75)
    assert torch.allclose(out.var, v * m / 0.75**2)  # the same mask on the variance
    assert 0.5 < (m == 0).float().mean() / 0.25 < 1.5
    again = VDPDropout(0.25, generator=torch.Generator().manual_seed(7))(Gaussian(mu, var=v))
    assert torch.equal(again.mean, out.mean)  # seeded: reproducible
    drop.eval()
    assert drop(Gaussian(mu, var=v)).var is v
    det = VDPDropout(0.25, deterministic=True).eval()
    assert det(Gaussian(mu, var=v)).var is None


@pytest.mark.parametrize("layout", ["nchw", "channels_last"])
def test_dropout_keep_rate_and_independence(layout):
    """Over 2^20 elements the kept fraction is 1 - p within 5 binomial sigmas, neighbours in
    memory and across channels are uncorrelated, and the mask has the input's strides."""
    x = torch.ones(64, 16, 32, 32)
    if layout == "channels_last":
        x = x.contiguous(memory_format=torch.channels_last)
    p = 0.2
    m = VDPDropout(p, generator=torch.Generator().manual_seed(3)).mask(x)
    assert m.stride() == x.stride()
    kept = (m > 0).double()
    n = kept.numel()
    assert abs(kept.mean().item() - (1 - p)) < 5 * ((p * (1 - p) / n) ** 0.5)
    assert torch.allclose(m[m > 0], torch.tensor(1 / (1 - p)))
    for a, b in ((kept[:, :-1], kept[:, 1:]), (kept[..., :-1], kept[..., 1:])):
        corr = torch.corrcoef(torch.stack([a.reshape(-1), b.reshape(-1)]))[0, 1]
        assert abs(corr.item()) < 5 / a.numel() ** 0.5
    other = VDPDropout(p, generator=torch.Generator().manual_seed(4)).mask(x)
    assert not torch.equal(other, m)


def test_softmax_jacobian_rule(gen):
    mu = torch.randn(4, 3, generator=gen, dtype=torch.float64)
    cov = random_spd(4, 3, 3, gen=gen)
    out = VDPSoftmax()(Gaussian(mu, cov=cov))
    for b in range(4):
        jac = torch.autograd.functional.jacobian(lambda x: torch.softmax(x, -1), mu[b])
        assert torch.allclose(out.cov[b], jac @ cov[b] @ jac.T)
    assert torch.allclose(out.mean.sum(-1), torch.ones(4, dtype=torch.float64))
    outd = VDPSoftmax()(Gaussian(mu, var=cov.diagonal(dim1=-2, dim2=-1)))
    ref = VDPSoftmax()(Gaussian(mu, cov=torch.diag_embed(cov.diagonal(dim1=-2, dim2=-1))))
    assert torch.allclose(outd.cov, ref.cov)


def test_softmax_small_variance_monte_carlo(gen):
    """First-order rule is accurate at small input variance (error O(Sigma))."""
    mu = torch.randn(4, 3, generator=gen, dtype=torch.float64)
    cov = random_spd(4, 3, 3, gen=gen, scale=1e-3)
    out = VDPSoftmax()(Gaussian(mu, cov=cov))
    p = torch.softmax(sample_gaussian(mu, cov, 100_000, gen), -1)
    assert mean_zscores(p, out.mean).max() < Z
    # compare covariances in relative terms (entries can be tiny)
    d = p - p.mean(0)
    mc = torch.einsum("nbi,nbj->bij", d, d) / p.shape[0]
    rel = (mc - out.cov).flatten(1).norm(dim=1) / mc.flatten(1).norm(dim=1)
    assert rel.max() < 0.05


def test_sequential_equals_manual_chain_and_sums_kl(gen):
    net = VDPSequential(VDPConv2d(1, 2, 3, padding=1), VDPFlatten(), VDPLinear(2 * 4 * 4, 3))
    x = torch.randn(2, 1, 4, 4, generator=gen)
    out = net(x)
    ref = net[2](net[1](net[0](x)))
    assert torch.equal(out.cov, ref.cov)
    assert torch.allclose(net.kl(), net[0].kl() + net[2].kl())


def test_linear_after_monte_carlo_chain(gen):
    """Linear rule is exact after a full-cov flatten too (chain conv -> flatten -> linear)."""
    lin = VDPLinear(4, 2, rho_init=-1.0).double()
    mu = torch.randn(1, 1, 2, 2, generator=gen, dtype=torch.float64)
    cov = random_spd(1, 1, 4, 4, gen=gen)
    g = VDPFlatten()(Gaussian(mu, cov=cov))
    assert torch.allclose(g.cov, cov[:, 0])
    out = lin(g)
    n = 100_000
    x = sample_gaussian(mu.reshape(1, 4), cov[:, 0], n, gen)
    s = lin.weight_var().view(1, -1, 1)
    w = lin.weight + s.sqrt() * torch.randn(n, 2, 4, generator=gen, dtype=torch.float64)
    y = torch.einsum("noi,nbi->nbo", w, x) + lin.bias
    assert cov_zscores(y, out.cov).max() < Z
