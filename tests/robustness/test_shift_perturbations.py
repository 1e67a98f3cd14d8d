"""Salt-and-pepper, blur, smooth PGD and the stealth attack against each detector signal."""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.ndimage
import torch

import activeslam
from activeslam.agents import load_actor
from activeslam.errors import ConfigError
from activeslam.robustness import (
    DEFAULT_LEVELS,
    NOISES,
    PGD,
    STEALTH_SIGNALS,
    Blur,
    SaltPepper,
    SmoothPGD,
    StealthPGD,
    gaussian_blur,
    immerkaer_sigma,
    make_perturbation,
)
from activeslam.sim.depth_camera import DepthCameraConfig

MODELS = Path(activeslam.__file__).parent / "models"


def _rngs(n, seed=0):
    return [np.random.default_rng([seed, i]) for i in range(n)]


@pytest.fixture(scope="module")
def shipped():
    """The original shipped agents (models/original), on which the attacks' effects below
    were measured: an untrained actor's outputs barely move under attack."""
    return {k: load_actor(MODELS / "original" / k) for k in ("bayes", "det")}


def test_every_noise_is_registered():
    assert set(DEFAULT_LEVELS) == set(NOISES)
    for noise in NOISES:
        assert make_perturbation(noise, DEFAULT_LEVELS[noise][-1]).name == noise


@pytest.mark.parametrize("p", [0.01, 0.1, 0.3])
def test_salt_pepper_replaces_a_fraction_p_by_zero_or_the_far_clip(p):
    x = torch.full((4, 1, 128, 128), 1.7)
    xa, n = SaltPepper(p)(None, x, _rngs(4))
    assert torch.equal(xa - x, n)
    hit = xa != x
    assert float(hit.float().mean()) == pytest.approx(p, rel=0.05)
    assert set(torch.unique(xa[hit]).tolist()) == {0.0, DepthCameraConfig().far}
    assert float((xa[hit] == 0).float().mean()) == pytest.approx(0.5, abs=0.03)
    assert SaltPepper(p).high == 4.0


def test_salt_pepper_depends_only_on_each_robots_generator():
    x = torch.rand(3, 1, 32, 32)
    _, n3 = SaltPepper(0.2, high=9.0)(None, x, _rngs(3))
    _, n1 = SaltPepper(0.2, high=9.0)(None, x[2:], _rngs(3)[2:])
    assert torch.equal(n3[2:], n1)
    assert torch.equal(SaltPepper(0.0)(None, x, _rngs(3))[0], x)
    with pytest.raises(ConfigError, match="fraction"):
        make_perturbation("salt_pepper", 1.5)


@pytest.mark.parametrize("sigma", [0.5, 1.0, 1.5, 2.0, 12.0])
def test_blur_is_scipys_gaussian_filter_with_nearest_border(frames, sigma):
    x = frames[:4]
    xa, n = Blur(sigma)(None, x, [])
    r = math.ceil(3 * sigma)
    ref = scipy.ndimage.gaussian_filter(
        x.double().numpy(), (0, 0, sigma, sigma), mode="nearest", radius=(0, 0, r, r)
    )
    np.testing.assert_allclose(xa.numpy(), ref, atol=2e-6)
    assert torch.equal(xa - x, n)
    assert torch.equal(Blur(0.0)(None, x, [])[0], x)
    const = torch.full((1, 1, 9, 9), 2.5, dtype=torch.float64)
    torch.testing.assert_close(gaussian_blur(const, sigma), const)


def _attack_loss(actor, x, xa):
    with torch.no_grad():
        clean = actor(x)
        a_hat = clean.mean.argmax(-1)
        return actor.attack_loss(clean, a_hat).mean(), actor.attack_loss(actor(xa), a_hat).mean()


@pytest.mark.parametrize("kind", ["bayes", "det"])
def test_smooth_pgd_keeps_sigma_hat_low_and_still_attacks(shipped, frames, kind):
    actor, eps = shipped[kind], 0.1
    s0 = immerkaer_sigma(frames)
    rise = {}
    for cls in (PGD, SmoothPGD):
        xa, n = cls(eps)(actor, frames, _rngs(len(frames)))
        assert n.abs().max() <= eps + 1e-6
        rise[cls] = float((immerkaer_sigma(xa) - s0).mean())
        l0, l1 = _attack_loss(actor, frames, xa)
        assert l1 > l0
    assert rise[PGD] > 0
    assert rise[SmoothPGD] < rise[PGD] / 3  # measured: about 1/100


def _signal(actor, x, name):
    """Each detector's per-frame signal at the predicted action (no gradient)."""
    with torch.no_grad():
        logits, pred = actor.logits_and_probs(x)
        a = pred.mean.argmax(-1, keepdim=True)
        if name == "variance":
            return actor.action_variances(pred).gather(-1, a).squeeze(-1)
        if name == "logit_variance":
            return actor.action_variances(logits).gather(-1, a).squeeze(-1)
        if name == "entropy":
            mu = pred.mean.clamp_min(1e-12)
            return -(mu * mu.log()).sum(-1)
        return immerkaer_sigma(x)


@pytest.mark.parametrize(
    "kind, signal",
    [("bayes", s) for s in STEALTH_SIGNALS] + [("det", "entropy"), ("det", "sigma_hat")],
)
def test_stealth_keeps_its_signal_below_what_pgd_gives(shipped, frames, kind, signal):
    """The penalised quantity relu(log s(x') - log s(x)), averaged over frames, is smaller
    under the stealth attack against s than under plain PGD at the same eps."""
    actor, eps = shipped[kind], 0.1
    s0 = _signal(actor, frames, signal).clamp_min(1e-12)
    excess = {}
    for name, attack in (("pgd", PGD(eps)), ("stealth", StealthPGD(eps, signal=signal))):
        xa, n = attack(actor, frames, _rngs(len(frames)))
        assert n.abs().max() <= eps + 1e-6
        s = _signal(actor, xa, signal).clamp_min(1e-12)
        excess[name] = float(torch.relu(torch.log(s / s0)).mean())
    # measured: variance 5.5 -> 0.42, entropy 3.3 -> 0.20 (DET 0.45 -> 0.07), logit variance
    # 0.09 -> 0; sigma_hat only 0.43 -> 0.37 (DET 0.49 -> 0.37): signed steps are rough
    bound = 0.95 if signal == "sigma_hat" else 0.5
    assert excess["stealth"] < bound * excess["pgd"]


def test_stealth_default_and_options():
    assert StealthPGD(0.1).signal == "variance"
    p = make_perturbation("stealth", 0.1, signal="entropy", penalty=3.0)
    assert (p.signal, p.penalty) == ("entropy", 3.0)
    assert make_perturbation("smooth_pgd", 0.1, smooth_sigma=1.0, steps=3).smooth_sigma == 1.0
    with pytest.raises(ConfigError, match="stealth signal"):
        make_perturbation("stealth", 0.1, signal="bald")
    with pytest.raises(ConfigError, match="smooth_sigma"):
        SmoothPGD(0.1, smooth_sigma=0.0)
    with pytest.raises(ConfigError, match="do not apply"):
        make_perturbation("pgd", 0.1, signal="entropy")
