"""Thesis actors: shapes, deterministic twin, determinism, KL."""

import torch

from activeslam.vdp import (
    VDPConv2d,
    VDPMaxPool2d,
    kl_divergence,
    thesis_code_actor,
    thesis_text_actor,
)
from activeslam.vdp.zoo import THESIS_CODE_KERNELS, THESIS_CODE_SIZES


def test_thesis_code_actor_structure_and_shapes(gen):
    net = thesis_code_actor()
    convs = [m for m in net if isinstance(m, VDPConv2d)]
    assert tuple(c.out_channels for c in convs) == THESIS_CODE_KERNELS
    assert tuple(c.kernel_size[0] for c in convs) == THESIS_CODE_SIZES
    assert sum(isinstance(m, VDPMaxPool2d) for m in net) == 5
    assert all(c.rho.shape == (c.out_channels,) for c in convs)  # one variance per kernel
    out = net(torch.rand(16, 1, 32, 32, generator=gen))
    assert out.mean.shape == (16, 3) and out.cov.shape == (16, 3, 3)
    assert net[-2].in_features == 128


def test_thesis_text_actor_shapes(gen):
    net = thesis_text_actor(n_actions=4, in_channels=2)
    out = net(torch.rand(2, 2, 32, 32, generator=gen))
    assert out.mean.shape == (2, 4) and out.cov.shape == (2, 4, 4)
    assert net[-2].in_features == 2048


def test_deterministic_actor_is_the_mean_path(gen):
    """Same weights: the DET actor computes exactly the VDP actor's mean (eval mode)."""
    bayes = thesis_code_actor().eval()
    det = thesis_code_actor(deterministic=True).eval()
    missing, unexpected = det.load_state_dict(bayes.state_dict(), strict=False)
    assert not missing and all("rho" in k for k in unexpected)
    x = torch.rand(3, 1, 32, 32, generator=gen)
    a, b = bayes(x), det(x)
    assert b.var is None and b.cov is None
    assert torch.allclose(a.mean, b.mean, atol=1e-6)
    assert not any("rho" in n for n, _ in det.named_parameters())
    assert kl_divergence(det).item() == 0.0 and kl_divergence(bayes).item() > 0.0


def test_same_seed_same_output(gen):
    outs = []
    for _ in range(2):
        torch.manual_seed(5)
        net = thesis_code_actor().train()
        x = torch.rand(4, 1, 32, 32, generator=torch.Generator().manual_seed(1))
        outs.append(net(x))
    assert torch.equal(outs[0].mean, outs[1].mean) and torch.equal(outs[0].cov, outs[1].cov)


def test_backward_reaches_every_parameter(gen):
    net = thesis_code_actor().train()
    out = net(torch.rand(4, 1, 32, 32, generator=gen))
    (out.cov.sum() + out.mean[:, 0].sum() + 1e-3 * kl_divergence(net)).backward()
    assert all(p.grad is not None and torch.isfinite(p.grad).all() for p in net.parameters())
