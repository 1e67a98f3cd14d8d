"""n-step returns against hand-computed values."""

import numpy as np
import pytest

from activeslam.agents.rollout import nstep_returns


def test_returns_bootstrap_at_the_end_only():
    r = np.array([[1.0], [2.0], [3.0]])
    f = np.zeros((3, 1), bool)
    boot = np.array([[9.0], [9.0], [10.0]])
    g = 0.9
    out = nstep_returns(r, f, f, boot, g)
    expect2 = 3 + g * 10
    expect1 = 2 + g * expect2
    expect0 = 1 + g * expect1
    np.testing.assert_allclose(out[:, 0], [expect0, expect1, expect2])


def test_termination_cuts_and_truncation_bootstraps():
    r = np.array([[1.0, 1.0], [-100.0, 1.0], [0.0, 1.0], [1.0, 1.0]])
    term = np.array([[0, 0], [1, 0], [0, 0], [0, 0]], bool)
    trunc = np.array([[0, 0], [0, 1], [0, 0], [0, 0]], bool)
    boot = np.array([[0.0, 0.0], [50.0, 7.0], [0.0, 0.0], [5.0, 5.0]])
    g = 0.5
    out = nstep_returns(r, term, trunc, boot, g)
    # robot 0: collision at t=1 -> no bootstrap through it (the 50 is ignored)
    assert out[1, 0] == pytest.approx(-100.0)
    assert out[0, 0] == pytest.approx(1 + g * -100.0)
    # t=2 of robot 0 is the autoreset step (reward 0); t=3 bootstraps from 5
    assert out[3, 0] == pytest.approx(1 + g * 5)
    # robot 1: time limit at t=1 -> bootstrap from V(final obs) = 7, not from t=2
    assert out[1, 1] == pytest.approx(1 + g * 7)
    assert out[0, 1] == pytest.approx(1 + g * out[1, 1])
    assert out[2, 1] == pytest.approx(1 + g * (1 + g * 5))
