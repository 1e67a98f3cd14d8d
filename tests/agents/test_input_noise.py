"""ActorPolicy's input noise (each frame's Immerkær sigma as a per-pixel input variance)
and the ``sigma_hat`` signal; the default path is unchanged."""

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from activeslam.agents import Actor, ActorPolicy
from activeslam.agents.noise_estimate import immerkaer_sigma
from activeslam.agents.policy import DEFAULT_SIGNALS, SIGNALS
from activeslam.errors import ConfigError
from activeslam.robustness import GaussianNoise
from activeslam.vdp import Gaussian


@pytest.fixture(scope="module")
def bayes():
    torch.manual_seed(0)
    return Actor("bayes").eval()


def _noisy(x, sigma, seed=3):
    return GaussianNoise(sigma)(None, x, [np.random.default_rng([seed, i]) for i in range(len(x))])[
        0
    ]


def test_first_conv_adds_the_closed_form_input_variance(bayes, frames):
    """var(sigma) - var(0) = conv(sigma^2, M^2) + s_j patchsum(sigma^2) (zero padding)."""
    conv, x, s2 = bayes.net[0], frames[:4].double(), 0.04
    conv = copy.deepcopy(conv).double()
    with torch.no_grad():
        rise = conv(Gaussian(x, var=torch.full_like(x, s2))).var - conv(Gaussian(x)).var
        ones = torch.full_like(x, s2)
        by_means = F.conv2d(ones, conv.weight**2, padding="same")
        by_weight_var = F.conv2d(ones, torch.ones_like(conv.weight), padding="same")
        by_weight_var = by_weight_var * F.softplus(conv.rho).view(1, -1, 1, 1)
    torch.testing.assert_close(rise, by_means + by_weight_var, rtol=1e-10, atol=1e-15)


def test_first_conv_input_variance_matches_monte_carlo_over_input_noise(bayes, frames):
    """With the weight noise off (s ~ 1e-13) the rise is the variance of conv(x + n, M) over
    n ~ N(0, sigma^2 I): an independent Monte Carlo with the weights at their means."""
    conv = copy.deepcopy(bayes.net[0]).double()
    with torch.no_grad():
        conv.rho.fill_(-30.0)
        x, sigma, n = frames[5:6].double(), 0.3, 4000
        rise = conv(Gaussian(x, var=torch.full_like(x, sigma**2))).var - conv(Gaussian(x)).var
        g = torch.Generator().manual_seed(0)
        acc, acc2 = 0.0, 0.0
        for _ in range(n // 500):
            y = F.conv2d(x + sigma * torch.randn(500, *x.shape[1:], generator=g, dtype=x.dtype),
                         conv.weight, conv.bias, padding="same")  # fmt: skip
            acc, acc2 = acc + y.sum(0), acc2 + (y * y).sum(0)
        mc = acc2 / n - (acc / n) ** 2
    rel = (mc / rise[0] - 1).abs()
    assert float(rel.max()) < 6 * (2 / n) ** 0.5  # the sampling error of a variance
    assert float(rel.mean()) < 0.03


def test_input_noise_raises_the_action_variance_with_the_noise(bayes, frames):
    """A fixed test actor on frames with more and more noise: Sigma[a_hat, a_hat] rises,
    and more with the input noise than without. (The shipped actor's weight-noise terms
    drown the input variance: its Sigma does not move in float32, docs/robustness.md.)"""
    means, plain = [], []
    for sigma in (0.1, 0.2, 0.5):
        x = _noisy(frames, sigma)
        with_noise = ActorPolicy(bayes, input_noise="immerkaer").act(x)
        without = ActorPolicy(bayes).act(x)
        np.testing.assert_array_equal(with_noise.probs, without.probs)  # the mean path
        assert (with_noise.signals["variance"] > without.signals["variance"]).all()
        means.append(with_noise.signals["variance"].mean())
        plain.append(without.signals["variance"].mean())
    assert np.all(np.diff(means) > 0)
    assert np.all(np.diff(np.array(means) - np.array(plain)) > 0)


def test_the_policy_feeds_sigma_hat_squared_per_pixel(bayes, frames):
    x = _noisy(frames, 0.1)
    choice = ActorPolicy(bayes, input_noise="immerkaer", signals=SIGNALS).act(x)
    sigma = immerkaer_sigma(x)
    var = (sigma**2).view(-1, 1, 1, 1).expand_as(x).contiguous()
    with torch.no_grad():
        _, pred = bayes.logits_and_probs(Gaussian(x, var=var))
    np.testing.assert_array_equal(choice.variances, Actor.action_variances(pred).numpy())
    np.testing.assert_array_equal(choice.signals["sigma_hat"], sigma.double().numpy())


def test_default_path_is_unchanged(bayes, frames):
    assert DEFAULT_SIGNALS == ("variance", "trace", "entropy", "logit_variance", "logit_trace")
    assert set(SIGNALS) == {*DEFAULT_SIGNALS, "sigma_hat"}
    det = Actor("det").eval()
    for actor, noise in ((bayes, None), (det, None), (det, "immerkaer")):
        ref = ActorPolicy(actor).act(frames)
        other = ActorPolicy(actor, input_noise=noise).act(frames)
        assert list(ref.signals) == list(other.signals)
        assert "sigma_hat" not in ref.signals
        for a, b in ((ref.actions, other.actions), (ref.probs, other.probs)):
            np.testing.assert_array_equal(a, b)
        assert (ref.variances is None) == (other.variances is None)
        if ref.variances is not None:
            np.testing.assert_array_equal(ref.variances, other.variances)
        for k in ref.signals:
            np.testing.assert_array_equal(ref.signals[k], other.signals[k])
    with torch.no_grad():
        _, pred = bayes.logits_and_probs(frames)
    np.testing.assert_array_equal(
        ActorPolicy(bayes).act(frames).variances, pred.cov.diagonal(0, -2, -1).numpy()
    )


def test_sigma_hat_signal_on_the_deterministic_actor(frames):
    choice = ActorPolicy(Actor("det"), signals=("entropy", "sigma_hat")).act(frames)
    np.testing.assert_array_equal(
        choice.signals["sigma_hat"], immerkaer_sigma(frames).double().numpy()
    )


def test_unknown_input_noise():
    with pytest.raises(ConfigError, match="input_noise"):
        ActorPolicy(Actor("det"), input_noise="gaussian")
