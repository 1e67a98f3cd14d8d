import pytest
import torch

from activeslam.vdp import Gaussian, as_gaussian


def test_flags_and_diag(gen):
    m = torch.randn(2, 3, generator=gen)
    v = torch.rand(2, 3, generator=gen)
    g = Gaussian(m, var=v)
    assert g.is_diagonal and not g.is_full and not g.is_deterministic
    assert torch.equal(g.diag(), v)
    full = Gaussian(m, cov=torch.diag_embed(v))
    assert full.is_full and not full.is_diagonal
    assert torch.equal(full.diag(), v)
    det = as_gaussian(m)
    assert det.is_deterministic and torch.equal(det.diag(), torch.zeros_like(m))
    assert as_gaussian(g) is g


def test_flat_cov_diag_and_blocks(gen):
    m = torch.randn(2, 3, 2, 2, generator=gen)
    v = torch.rand(2, 3, 2, 2, generator=gen)
    full = Gaussian(m, var=v).flat_cov(event_dims=3)
    assert full.shape == (2, 12, 12)
    assert torch.equal(full, torch.diag_embed(v.flatten(1)))
    a = torch.randn(2, 3, 4, 4, generator=gen)
    cov = a @ a.transpose(-1, -2)
    blocks = Gaussian(m, cov=cov).flat_cov(event_dims=3)
    for b in range(2):
        assert torch.equal(blocks[b], torch.block_diag(*cov[b]))
    assert Gaussian(m, cov=cov).diag().shape == m.shape


def test_scaled_full_and_diag(gen):
    m = torch.randn(2, 3, generator=gen)
    a = torch.randn(2, 3, 3, generator=gen)
    cov = a @ a.transpose(-1, -2)
    g = torch.randn(2, 3, generator=gen)
    out = Gaussian(m, cov=cov).scaled(m, g)
    ref = torch.diag_embed(g) @ cov @ torch.diag_embed(g)
    assert torch.allclose(out.cov, ref, atol=1e-6)
    outd = Gaussian(m, var=cov.diagonal(dim1=-2, dim2=-1)).scaled(m, g)
    assert torch.allclose(outd.var, ref.diagonal(dim1=-2, dim2=-1), atol=1e-6)


def test_flat_cov_bad_shape():
    g = Gaussian(torch.zeros(2, 3, 4, 4), cov=torch.zeros(2, 3, 4, 4, 2, 2))
    with pytest.raises(ValueError):
        g.flat_cov(event_dims=3)
