"""The acting modes that let the variance shape the action: Thompson and risk-averse."""

import numpy as np
import pytest
import torch

from activeslam.agents import Actor, ActorPolicy
from activeslam.errors import ConfigError
from activeslam.vdp import Gaussian


def _probs(mu, var) -> Gaussian:
    return Gaussian(torch.tensor(mu), cov=torch.diag_embed(torch.tensor(var)))


def test_risk_averse_takes_the_best_lower_confidence_bound():
    pred = _probs([[0.5, 0.4, 0.1], [0.5, 0.4, 0.1]], [[0.09, 0.0001, 0.0], [0.0001, 0.0, 0.0]])
    for k, expect in ((0.0, [0, 0]), (1.0, [1, 0]), (3.0, [1, 0])):
        mu, sd = pred.mean.numpy(), np.sqrt(np.diagonal(pred.cov.numpy(), axis1=1, axis2=2))
        assert (mu - k * sd).argmax(-1).tolist() == expect  # the rule, by hand
        choice = ActorPolicy(Actor("bayes"), "risk-averse", risk=k).choose(pred)
        assert choice.actions.tolist() == expect


def test_thompson_draws_actions_as_often_as_the_logits_gaussian_wins():
    m = torch.tensor([0.3, 0.0, -0.2], dtype=torch.float64)
    a = torch.tensor([[1.0, 0.4, 0.0], [0.0, 0.8, 0.3], [0.2, 0.0, 0.5]], dtype=torch.float64)
    s = a @ a.T
    n = 4000
    logits = Gaussian(m.expand(n, 3).clone(), cov=s.expand(n, 3, 3).clone())
    probs = _probs([[0.4, 0.3, 0.3]] * n, [[0.01, 0.01, 0.01]] * n)
    policy = ActorPolicy(Actor("bayes"), "thompson")
    policy.reset(range(n))
    drawn = np.concatenate([policy.choose(probs, logits).actions for _ in range(5)])
    ref = np.random.default_rng(0).multivariate_normal(m.numpy(), s.numpy(), 200_000)
    expect = np.bincount(ref.argmax(-1), minlength=3) / len(ref)
    assert np.bincount(drawn, minlength=3) / len(drawn) == pytest.approx(expect, abs=0.015)
    again = ActorPolicy(Actor("bayes"), "thompson")
    again.reset(range(n))
    assert np.array_equal(again.choose(probs, logits).actions, drawn[:n])  # seeded per robot


def test_thompson_needs_reset_and_is_greedy_without_a_covariance():
    probs = _probs([[0.2, 0.7, 0.1]], [[0.1, 0.1, 0.1]])
    logits = Gaussian(torch.zeros(1, 3), cov=torch.eye(3)[None])
    with pytest.raises(ConfigError, match="reset"):
        ActorPolicy(Actor("bayes"), "thompson").choose(probs, logits)
    det = ActorPolicy(Actor("det"), "thompson")
    det.reset([0])
    assert det.choose(Gaussian(torch.tensor([[0.2, 0.7, 0.1]]))).actions.tolist() == [1]


def test_act_splits_at_the_softmax_without_changing_the_prediction():
    torch.manual_seed(0)
    actor = Actor("bayes").eval()
    obs = torch.rand(5, 1, 32, 32) * 4
    with torch.no_grad():
        whole = actor(obs)
        logits = actor.net[:-1](obs)
    choice = ActorPolicy(actor, "greedy").act(obs)
    assert np.array_equal(choice.probs, whole.mean.numpy())
    assert np.array_equal(choice.variances, whole.cov.diagonal(dim1=-2, dim2=-1).numpy())
    s = logits.cov.diagonal(dim1=-2, dim2=-1).double().numpy()
    a_hat = whole.mean.argmax(-1).numpy()
    assert choice.signals["logit_variance"] == pytest.approx(s[np.arange(5), a_hat])
    assert choice.signals["logit_trace"] == pytest.approx(s.sum(-1))
    assert "logit_variance" not in ActorPolicy(Actor("det"), "greedy").act(obs).signals
