"""The variance path at the ends of the float range (docs/vdp.md, "Numerics").

Covariances stay finite, symmetric and PSD for any finite input whose mean is finite
(property tests over input magnitudes 1e-30 .. 1e30); the softmax Jacobian is computed
without cancellation; variances float32 cannot represent are floored and flagged
(``Gaussian.unresolved``); inputs beyond the float range are reported
(``finite_input`` / ``check_finite_input``).
"""

from __future__ import annotations

import copy
from datetime import timedelta
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import activeslam
from activeslam.vdp import (
    VDPELU,
    Gaussian,
    VDPBatchNorm2d,
    VDPConv2d,
    VDPDropout,
    VDPExactReLU,
    VDPFlatten,
    VDPLinear,
    VDPMaxPool2d,
    VDPReLU,
    VDPSigmoid,
    VDPSoftmax,
    VDPTanh,
    thesis_code_actor,
)

TINY = torch.finfo(torch.float32).tiny
# The original shipped Bayes actor (models/original): the trained network these numerics
# were measured on (docs/vdp.md, "Numerics").
SHIPPED = Path(activeslam.__file__).parent / "models" / "original" / "bayes"
CI = settings(max_examples=50, deadline=timedelta(seconds=5), derandomize=True, database=None)
SLOW = settings(max_examples=1000, deadline=timedelta(seconds=5), database=None)


def assert_cov_ok(cov: torch.Tensor, tol: float = 1e-4) -> None:
    """Finite, exactly symmetric, eigenvalues >= -tol * max |eigenvalue| (per matrix)."""
    assert torch.isfinite(cov).all()
    assert torch.equal(cov, cov.transpose(-1, -2))
    eig = torch.linalg.eigvalsh(cov.double())
    scale = eig.abs().amax(-1, keepdim=True).clamp_min(1e-300)
    assert (eig >= -tol * scale).all(), eig.min()


def assert_second_moment_ok(out: Gaussian) -> None:
    if out.cov is not None:
        assert_cov_ok(out.cov)
    if out.var is not None:
        assert torch.isfinite(out.var).all() and (out.var >= 0).all()


def _var_ahat(out: Gaussian) -> torch.Tensor:
    a = out.mean.argmax(-1)
    return out.cov[torch.arange(len(a)), a, a]


@pytest.fixture(scope="module")
def shipped():
    from activeslam.agents import load_actor

    return load_actor(SHIPPED).eval()


def _noisy(frames: torch.Tensor, sigma: float, seed: int = 0) -> torch.Tensor:
    """frames + N(0, sigma^2) drawn in float64 and cast, as the evaluation adds noise."""
    n = np.random.default_rng(seed).standard_normal(frames.shape) * sigma
    with np.errstate(over="ignore"):
        return torch.from_numpy((frames.numpy() + n).astype(np.float32))


# -- the shipped actor -------------------------------------------------------------------
@pytest.mark.parametrize("sigma", [1e6, 1e12, 1e18, 1e20, 1e30])
def test_shipped_actor_far_out_of_range_noise_gives_finite_psd_floored_sigma(
    shipped, frames, sigma
):
    """Before: Sigma[a_hat, a_hat] 0 / denormal at 1e6, NaN from ~1e18 on."""
    x = _noisy(frames[:8], sigma)
    assert torch.isfinite(x).all()
    with torch.no_grad():
        out = shipped(x)
    assert_cov_ok(out.cov)
    assert (out.cov.diagonal(dim1=-2, dim2=-1) >= TINY).all()  # a normal float, never 0
    assert torch.allclose(out.mean.sum(-1), torch.ones(8))
    a = out.mean.argmax(-1)
    # saturated softmax: the first-order variance is below float32, and says so
    assert out.unresolved()[torch.arange(8), a].all()


def test_all_invalid_frame_is_floored_and_flagged_not_zero(shipped):
    """Before: the all-zero (all-invalid) frame had a covariance of exactly 0."""
    with torch.no_grad():
        out = shipped(torch.zeros(2, 1, 32, 32))
    d = out.cov.diagonal(dim1=-2, dim2=-1)
    assert (d == TINY).all() and out.unresolved().all()
    assert_cov_ok(out.cov)


def test_shipped_actor_sigma_is_float64_accurate_on_real_frames(shipped, frames):
    """Sigma[a_hat, a_hat] within 1e-4 (relative) of the float64 twin wherever float32
    can hold it, at the floor where it cannot (before: 0.5 relative error on the frames
    whose p_a is near 1, from the cancellation in p_a - p_a^2)."""
    ref = copy.deepcopy(shipped).double()
    for sigma in (0.0, 0.1, 0.5):
        x = _noisy(frames, sigma, seed=3)
        with torch.no_grad():
            v32 = _var_ahat(shipped(x)).double()
            v64 = _var_ahat(ref(x.double()))
        ok = v64 >= 1e-30
        assert ok.sum() >= 20
        rel = ((v32 - v64).abs() / v64)[ok]
        assert rel.max() < 1e-4, (sigma, rel.max())
        assert (v32[v64 < TINY] == TINY).all()


def test_input_check_reports_frames_beyond_float32(shipped, frames):
    from activeslam.vdp import check_finite_input, finite_input, input_limit

    assert input_limit() == 2.0**48
    assert finite_input(frames).all()
    check_finite_input(frames)  # clean frames pass
    x = frames[:4].clone()
    x[1, 0, 3, 3] = 1e20  # beyond the limit
    x[3] = _noisy(frames[3:4], 1e300)[0]  # float32 overflow of the input itself: inf
    assert finite_input(x).tolist() == [True, False, True, False]
    with pytest.raises(ValueError) as err:
        check_finite_input(x)
    msg = str(err.value)
    assert "\n" not in msg and "sample 1" in msg and "1e+20" in msg and "2 of 4" in msg
    with pytest.raises(ValueError, match=r"sample 0 has \d+ non-finite"):
        check_finite_input(x[3:])
    assert finite_input(torch.tensor([1.0, float("nan")])).item() is False


# -- single layers -----------------------------------------------------------------------
def test_softmax_jacobian_has_no_cancellation_for_confident_predictions():
    """p_a = 1 - 1.2e-5 and p_a = 1 - 1e-13 (rounds to 1 in float32) against float64."""
    for gap in (12.0, 30.0):
        mu = torch.tensor([[0.0, gap, -1.0]], dtype=torch.float64)
        var = torch.tensor([[1.0, 2.0, 0.5]], dtype=torch.float64)
        ref = VDPSoftmax()(Gaussian(mu, var=var)).cov
        got = VDPSoftmax()(Gaussian(mu.float(), var=var.float())).cov.double()
        assert torch.allclose(got, ref, rtol=1e-5, atol=0.0), (gap, got, ref)


@pytest.mark.parametrize("mu", [1e20, -1e20, 1e30])
def test_layers_do_not_overflow_to_inf_or_nan(mu):
    """Before: mu^2 overflowed to inf and met a zero ELU slope (inf * 0 = NaN)."""
    x = torch.full((2, 2, 6, 6), mu)
    x[:, :, ::2] *= -1.0
    net = [VDPConv2d(2, 3, 3, padding=1), VDPELU(), VDPBatchNorm2d(3).eval()]
    h, variances = Gaussian(x), []
    for layer in net:
        h = layer(h)
        assert torch.isfinite(h.var).all() and (h.var >= 0).all()
        variances.append(h.var)
    lin = VDPLinear(108, 4)(VDPFlatten()(h))
    assert_cov_ok(lin.cov)
    assert_cov_ok(VDPSoftmax()(lin).cov)
    ex = VDPExactReLU()(Gaussian(x, var=torch.full_like(x, 1e-6)))
    assert torch.isfinite(ex.var).all() and torch.isfinite(ex.mean).all()
    from activeslam.vdp import variance_ceiling

    assert all((v <= variance_ceiling()).all() for v in variances)  # saturated, not inf


def test_saturation_scales_a_covariance_as_a_whole_and_is_identity_below():
    from activeslam.vdp.numerics import saturate_cov, variance_ceiling

    c = variance_ceiling()
    a = torch.randn(3, 4, 4, generator=torch.Generator().manual_seed(0))
    cov = a @ a.mT
    assert torch.equal(saturate_cov(cov), cov)
    big = cov.double() * 1e35
    sat = saturate_cov(big.float())
    assert (sat.diagonal(dim1=-2, dim2=-1).amax(-1) <= c * (1 + 1e-6)).all()
    assert_cov_ok(sat)


def _layer(name: str, rho: float):
    """(module, input kind: 'vec' (B, 5) or 'map' (B, 2, 4, 4), full-cov input allowed)."""
    return {
        "linear": (lambda: VDPLinear(5, 4, rho_init=rho), "vec", True),
        "linear-weight-diag": (
            lambda: VDPLinear(5, 4, rho_init=rho, variance="weight", full_cov=False),
            "vec",
            True,
        ),
        "conv": (lambda: VDPConv2d(2, 3, 3, padding=1, rho_init=rho), "map", False),
        "conv-weight": (
            lambda: VDPConv2d(2, 3, 3, padding=1, rho_init=rho, variance="weight"),
            "map",
            False,
        ),
        "conv-spatial": (
            lambda: VDPConv2d(2, 3, 3, padding=1, rho_init=rho, spatial=True),
            "map",
            True,
        ),
        "elu": (VDPELU, "map", True),
        "elu-alpha2": (lambda: VDPELU(alpha=2.0), "map", True),
        "relu": (VDPReLU, "map", True),
        "tanh": (VDPTanh, "vec", True),
        "sigmoid": (VDPSigmoid, "vec", True),
        "exact-relu": (VDPExactReLU, "vec", True),
        "batchnorm": (lambda: _bn_with_gain(), "map", True),
        "dropout": (lambda: VDPDropout(0.5, torch.Generator().manual_seed(0)), "map", True),
        "maxpool": (lambda: VDPMaxPool2d(2), "map", True),
        "flatten": (VDPFlatten, "map", True),
        "softmax": (VDPSoftmax, "vec", True),
    }[name]


def _bn_with_gain() -> VDPBatchNorm2d:
    bn = VDPBatchNorm2d(2).eval()
    bn.running_var.fill_(1e-4)  # a_c^2 ~ 1e4: variances grow
    return bn


LAYERS = [
    "linear",
    "linear-weight-diag",
    "conv",
    "conv-weight",
    "conv-spatial",
    "elu",
    "elu-alpha2",
    "relu",
    "tanh",
    "sigmoid",
    "exact-relu",
    "batchnorm",
    "dropout",
    "maxpool",
    "flatten",
    "softmax",
]


def _gaussian(kind: str, form: str, mu_exp: float, var_exp: float, seed: int) -> Gaussian:
    gen = torch.Generator().manual_seed(seed)
    shape = (2, 5) if kind == "vec" else (2, 2, 4, 4)
    mean = torch.randn(shape, generator=gen, dtype=torch.float64) * 10.0**mu_exp
    v = 10.0**var_exp
    if form == "det":
        return Gaussian(mean.float())
    if form == "var":
        return Gaussian(mean.float(), var=(torch.rand(shape, generator=gen) * v).float())
    n = shape[-1] if kind == "vec" else 16
    batch = shape[:-1] if kind == "vec" else shape[:2]
    a = torch.randn(*batch, n, n, generator=gen, dtype=torch.float64)
    cov = a @ a.mT
    cov = cov * (v / cov.diagonal(dim1=-2, dim2=-1).amax(-1)[..., None, None])  # peak v
    cov = (0.5 * (cov + cov.mT)).float()
    return Gaussian(mean.float(), cov=0.5 * (cov + cov.mT))


def _check_layer(name, form, mu_exp, var_exp, rho, seed):
    make, kind, full_ok = _layer(name, rho)
    if form == "cov" and not full_ok:
        form = "var"
    torch.manual_seed(seed)
    layer = make()
    layer.train(name == "dropout")
    x = _gaussian(kind, form, mu_exp, var_exp, seed)
    with torch.no_grad():
        out = layer(x)
    assert torch.isfinite(out.mean).all()
    assert_second_moment_ok(out)


_layer_args = dict(
    name=st.sampled_from(LAYERS),
    form=st.sampled_from(["det", "var", "cov"]),
    mu_exp=st.floats(-30.0, 30.0),
    var_exp=st.floats(-30.0, 38.0),  # up to float32's max (above the ceiling, too)
    rho=st.sampled_from([-6.9, 0.0, 3.0]),
    seed=st.integers(0, 2**31 - 1),
)


@CI
@given(**_layer_args)
def test_single_layers_keep_covariances_finite_and_psd(name, form, mu_exp, var_exp, rho, seed):
    _check_layer(name, form, mu_exp, var_exp, rho, seed)


@pytest.mark.slow
@SLOW
@given(**_layer_args)
def test_single_layers_keep_covariances_finite_and_psd_many(name, form, mu_exp, var_exp, rho, seed):
    _check_layer(name, form, mu_exp, var_exp, rho, seed)


# -- the thesis actor --------------------------------------------------------------------
_RANDOM_ACTOR = thesis_code_actor().eval()


def _frame(kind: str, exp: float, seed: int) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    base = 5.0 * torch.rand(2, 1, 32, 32, generator=gen, dtype=torch.float64)
    if kind == "scaled":
        x = base * 10.0**exp
    elif kind == "noise":
        x = base + torch.randn(base.shape, generator=gen, dtype=torch.float64) * 10.0**exp
    elif kind == "constant":
        x = torch.full_like(base, 10.0**exp)
    else:  # mostly invalid (0) with a few huge or tiny pixels
        x = torch.zeros_like(base)
        x[:, :, ::7, ::5] = 10.0**exp
    return x.float()


def _check_actor(net, kind, exp, seed):
    x = _frame(kind, exp, seed)
    assert torch.isfinite(x).all()
    with torch.no_grad():
        out = net(x)
    assert torch.isfinite(out.mean).all()
    assert torch.allclose(out.mean.sum(-1), torch.ones(2), atol=1e-5)
    assert_cov_ok(out.cov)
    assert (out.cov.diagonal(dim1=-2, dim2=-1) >= TINY).all()


_actor_args = dict(
    kind=st.sampled_from(["scaled", "noise", "constant", "sparse"]),
    exp=st.floats(-30.0, 30.0),
    seed=st.integers(0, 2**31 - 1),
)


@CI
@given(**_actor_args)
def test_thesis_actor_covariance_finite_psd_for_inputs_up_to_1e30(kind, exp, seed):
    _check_actor(_RANDOM_ACTOR, kind, exp, seed)


@pytest.mark.slow
@SLOW
@given(**_actor_args)
def test_thesis_actor_covariance_finite_psd_for_inputs_up_to_1e30_many(kind, exp, seed):
    _check_actor(_RANDOM_ACTOR, kind, exp, seed)


@CI
@given(**_actor_args)
def test_shipped_actor_covariance_finite_psd_for_inputs_up_to_1e30(shipped, kind, exp, seed):
    _check_actor(shipped, kind, exp, seed)
