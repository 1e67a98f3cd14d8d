"""Immerkær's noise sigma (CVIU 1996): known noise, annihilated planes, a scipy reference."""

import math

import numpy as np
import pytest
import scipy.signal
import torch

from activeslam.robustness import immerkaer_sigma

MASK = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], dtype=np.float64)


def _reference(frames: np.ndarray) -> np.ndarray:
    """Immerkær's eq 3 with scipy's valid 2-D convolution, frame by frame (float64)."""
    out = []
    for f in frames.reshape(-1, *frames.shape[-2:]).astype(np.float64):
        h, w = f.shape
        resp = scipy.signal.convolve2d(f, MASK, mode="valid")
        out.append(math.sqrt(math.pi / 2) / (6 * (w - 2) * (h - 2)) * np.abs(resp).sum())
    return np.array(out)


def _ramp(h=32, w=32, a=0.7, b=0.03, c=-0.02):
    i, j = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    return a + b * i + c * j


@pytest.mark.parametrize("sigma", [0.01, 0.1, 0.5])
@pytest.mark.parametrize("background", ["constant", "ramp"])
def test_iid_gaussian_noise_gives_its_sigma(sigma, background):
    rng = np.random.default_rng(0)
    base = np.full((32, 32), 1.5) if background == "constant" else _ramp()
    frames = base + sigma * rng.standard_normal((400, 1, 32, 32))
    est = immerkaer_sigma(frames)
    assert est.shape == (400,)
    assert est.mean() == pytest.approx(sigma, rel=0.02)  # unbiased; ~0.3% standard error
    assert np.abs(est / sigma - 1).max() < 0.25  # every frame: ~5 standard errors


def test_planes_and_the_bilinear_term_are_annihilated():
    i, j = np.meshgrid(np.arange(32.0), np.arange(32.0), indexing="ij")
    exact = (1 + 2 * i - 3 * j + i * j)[None]  # integers: the arithmetic is exact
    assert immerkaer_sigma(exact)[0] == 0.0
    assert immerkaer_sigma(torch.from_numpy(exact))[0] == 0.0
    plane = _ramp()[None, None]
    assert immerkaer_sigma(plane)[0] < 1e-14
    assert float(immerkaer_sigma(torch.tensor(plane, dtype=torch.float32))[0]) < 1e-6


def test_matches_scipy_convolve2d(frames):
    rng = np.random.default_rng(1)
    arbitrary = rng.uniform(0.0, 4.0, (5, 1, 17, 23))
    np.testing.assert_allclose(immerkaer_sigma(arbitrary), _reference(arbitrary), rtol=1e-12)
    depth = frames.numpy()
    np.testing.assert_allclose(immerkaer_sigma(depth), _reference(depth), rtol=1e-5)


def test_torch_and_numpy_agree_in_kind_dtype_and_shape(frames):
    x64 = frames.double()
    t = immerkaer_sigma(x64)
    n = immerkaer_sigma(x64.numpy())
    assert isinstance(t, torch.Tensor) and isinstance(n, np.ndarray)
    assert t.dtype == torch.float64 and n.dtype == np.float64
    np.testing.assert_allclose(t.numpy(), n, rtol=1e-12)
    t32, n32 = immerkaer_sigma(frames), immerkaer_sigma(frames.numpy())
    assert t32.dtype == torch.float32 and n32.dtype == np.float32
    np.testing.assert_allclose(t32.numpy(), n32, rtol=1e-5)
    np.testing.assert_array_equal(immerkaer_sigma(frames[:, 0]).numpy(), t32.numpy())  # (B, H, W)
    assert immerkaer_sigma(np.zeros((2, 5, 5), dtype=np.int64)).dtype == np.float64


def test_torch_path_is_differentiable():
    x = torch.rand(3, 1, 8, 9, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(immerkaer_sigma, (x,))


@pytest.mark.parametrize("shape", [(2, 3, 8, 8), (8, 8), (2, 1, 2, 8)])
def test_rejects_other_shapes(shape):
    with pytest.raises(ValueError, match="immerkaer_sigma"):
        immerkaer_sigma(np.zeros(shape))
