"""Signals of predictive samples (MC dropout, ensembles) against closed forms and numpy."""

import numpy as np
import pytest
import torch

from activeslam.agents.sample_signals import SAMPLE_SIGNALS, sample_choice, sample_signals
from activeslam.errors import ConfigError

LOG2 = np.log(2.0)


def _entropy(p):
    return -sum(x * np.log(x) for x in p if x > 0)


def test_identical_samples_carry_no_mutual_information():
    p = np.array([0.2, 0.5, 0.3])
    s = sample_signals(np.broadcast_to(p, (4, 1, 3)))
    assert set(s) == set(SAMPLE_SIGNALS)
    assert s["mutual_information"][0] == pytest.approx(0.0, abs=1e-15)
    assert s["predictive_entropy"][0] == pytest.approx(_entropy(p))
    assert s["expected_entropy"][0] == pytest.approx(_entropy(p))
    assert s["variance"][0] == 0.0 and s["trace"][0] == 0.0
    assert all(v.dtype == np.float64 and v.shape == (1,) for v in s.values())


def test_two_disagreeing_one_hot_samples():
    s = sample_signals(torch.tensor([[[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]]))
    assert s["predictive_entropy"][0] == pytest.approx(LOG2)
    assert s["entropy"][0] == pytest.approx(LOG2)
    assert s["expected_entropy"][0] == 0.0
    assert s["mutual_information"][0] == pytest.approx(LOG2)
    # a_hat = argmax [0.5, 0.5, 0] = 0; Var of (1, 0) = 0.25; trace 0.25 + 0.25 + 0
    assert s["variance"][0] == pytest.approx(0.25) and s["trace"][0] == pytest.approx(0.5)


def test_uniform_sample_is_all_aleatoric():
    s = sample_signals(np.full((3, 2, 4), 0.25))
    np.testing.assert_allclose(s["predictive_entropy"], np.log(4))
    np.testing.assert_allclose(s["expected_entropy"], np.log(4))
    np.testing.assert_allclose(s["mutual_information"], 0.0, atol=1e-15)


def test_matches_an_independent_numpy_computation():
    rng = np.random.default_rng(0)
    p = rng.dirichlet(np.ones(3) * 0.7, size=(8, 5))  # (T, B, A)
    s = sample_signals(torch.from_numpy(p).float())
    p = torch.from_numpy(p).float().double().numpy()  # what the function saw
    for b in range(5):
        mean = p[:, b].sum(0) / 8
        h_pred = _entropy(mean)
        h_exp = sum(_entropy(p[t, b]) for t in range(8)) / 8
        var = ((p[:, b] - mean) ** 2).sum(0) / 8
        a_hat = int(np.argmax(mean))
        assert s["predictive_entropy"][b] == pytest.approx(h_pred, rel=1e-12)
        assert s["expected_entropy"][b] == pytest.approx(h_exp, rel=1e-12)
        assert s["mutual_information"][b] == pytest.approx(max(h_pred - h_exp, 0), abs=1e-12)
        assert s["variance"][b] == pytest.approx(var[a_hat], rel=1e-12)
        assert s["trace"][b] == pytest.approx(var.sum(), rel=1e-12)
    assert np.all(s["mutual_information"] >= 0)


def test_sample_choice():
    p = torch.tensor([[[0.6, 0.4, 0.0]], [[0.0, 0.2, 0.8]]])
    c = sample_choice(p)
    assert c.actions.tolist() == [2] and c.actions.dtype == np.int64  # mean (0.3, 0.3, 0.4)
    np.testing.assert_allclose(c.probs, [[0.3, 0.3, 0.4]], atol=1e-7)
    np.testing.assert_allclose(c.variances, [[0.09, 0.01, 0.16]], atol=1e-7)
    assert c.signals["variance"] == pytest.approx([0.16], abs=1e-7)
    assert c.variance == pytest.approx([0.16], abs=1e-7)
    draws = [sample_choice(p, "sample", torch.Generator().manual_seed(3)).actions for _ in "ab"]
    assert draws[0].tolist() == draws[1].tolist() and draws[0][0] in (0, 1, 2)
    with pytest.raises(ConfigError, match="mode"):
        sample_choice(p, "override")
    with pytest.raises(ConfigError, match=r"\(T, B, A\)"):
        sample_signals(np.zeros((2, 3)))
