"""Optimality criteria against closed forms; graph D-opt against the exact FIM log-det."""

import math

import gtsam
import numpy as np
import pytest

from activeslam.slam.optimality import (
    a_opt,
    d_opt,
    e_opt,
    graph_log_det,
    t_opt,
    weighted_laplacian,
)


def _rot3(rng):
    q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    return q


def test_closed_forms_diagonal_and_rotated():
    rng = np.random.default_rng(0)
    lam = np.array([0.04, 0.01, 0.0025])
    for cov in (np.diag(lam), (q := _rot3(rng)) @ np.diag(lam) @ q.T):
        assert t_opt(cov) == pytest.approx(lam.mean())
        assert a_opt(cov) == pytest.approx(3 / np.sum(1 / lam))
        assert d_opt(cov) == pytest.approx(np.prod(lam) ** (1 / 3))
        assert d_opt(cov) == pytest.approx(math.exp(np.mean(np.log(lam))))  # eq 2.1
        assert e_opt(cov) == pytest.approx(lam.max())


def test_batch_and_ordering():
    rng = np.random.default_rng(1)
    lams = rng.uniform(1e-4, 1.0, size=(5, 4, 3))
    covs = np.zeros((5, 4, 3, 3))
    for idx in np.ndindex(5, 4):
        q = _rot3(rng)
        covs[idx] = q @ np.diag(lams[idx]) @ q.T
    np.testing.assert_allclose(d_opt(covs), np.exp(np.log(lams).mean(-1)), rtol=1e-9)
    np.testing.assert_allclose(t_opt(covs), lams.mean(-1), rtol=1e-9)
    np.testing.assert_allclose(a_opt(covs), 3 / (1 / lams).sum(-1), rtol=1e-9)
    np.testing.assert_allclose(e_opt(covs), lams.max(-1), rtol=1e-9)
    # harmonic <= geometric <= arithmetic <= max
    assert np.all(a_opt(covs) <= d_opt(covs) + 1e-15)
    assert np.all(d_opt(covs) <= t_opt(covs) + 1e-15)
    assert np.all(t_opt(covs) <= e_opt(covs) + 1e-15)


def test_floor_keeps_singular_finite():
    cov = np.diag([1.0, 0.0, -1e-20])
    assert d_opt(cov, floor=1e-12) == pytest.approx((1e-24) ** (1 / 3))
    assert np.isfinite(a_opt(cov)) and a_opt(cov) > 0
    with pytest.raises(ValueError):
        d_opt(np.zeros(3))


def _random_graph(rng, n, n_loops, omega_fn):
    """A random Pose2 graph: a chain plus random loop edges; exact FIM log-det by GTSAM."""
    poses = [gtsam.Pose2(0, 0, 0)]
    for _ in range(n - 1):
        poses.append(poses[-1].compose(gtsam.Pose2(rng.uniform(0.1, 0.4), 0, rng.normal(0, 0.3))))
    pairs = [(i, i + 1) for i in range(n - 1)]
    while len(pairs) < n - 1 + n_loops:
        i, j = sorted(rng.choice(n, 2, replace=False))
        if j > i + 1:
            pairs.append((int(i), int(j)))
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for k, p in enumerate(poses):
        values.insert(k, p)
    prior = np.diag([1e4, 1e4, 1e4])
    graph.add(gtsam.PriorFactorPose2(0, poses[0], gtsam.noiseModel.Gaussian.Information(prior)))
    edges = []
    for i, j in pairs:
        om = omega_fn(rng)
        noise = gtsam.noiseModel.Gaussian.Information(om)
        graph.add(gtsam.BetweenFactorPose2(i, j, poses[i].between(poses[j]), noise))
        edges.append((i, j, om))
    info = graph.linearize(values).hessian()[0]
    exact = np.linalg.slogdet(info)[1]
    lap = weighted_laplacian(n, edges, [(0, prior)])
    return exact, graph_log_det(lap), edges, prior


def test_graph_d_opt_lower_bound_khosoussi():
    """Khosoussi et al. (2014, 2019): with Omega = diag(tp, tp, tt) of one ratio tp/tt,
    3 log det(L~_w) = 2 log det(L~_p) + log det(L~_theta) <= log det(FIM)
    <= 2 log det(L~_p) + log det(L~_theta + C); and the gap is small."""
    rng = np.random.default_rng(2)
    for _ in range(10):
        s = rng.uniform(0.5, 2.0)

        def omega(r, s=s):
            return s * np.diag([400.0, 400.0, 2500.0]) * r.uniform(0.5, 2)

        n = int(rng.integers(8, 40))
        exact, logdet_lw, _, _ = _random_graph(rng, n, int(rng.integers(1, n)), omega)
        approx = 3 * logdet_lw
        assert approx <= exact + 1e-6, (approx, exact)
        # Placed & Castellanos: the approximation is tight (relative error of log det)
        assert (exact - approx) / abs(exact) < 0.05


def test_graph_d_opt_fails_with_wrong_weights():
    """The check can fail: weights det(Omega) (no 1/3 power) violate the relation badly."""
    rng = np.random.default_rng(3)

    def omega(r):
        return np.diag([400.0, 400.0, 2500.0])

    exact, logdet_lw, edges, prior = _random_graph(rng, 20, 10, omega)
    wrong = weighted_laplacian(20, [(i, j, om**3) for i, j, om in edges], [(0, prior**3)])
    assert abs(3 * graph_log_det(wrong) - exact) / abs(exact) > 0.5
    assert abs(3 * logdet_lw - exact) / abs(exact) < 0.05


def test_graph_d_opt_anisotropic_approximation():
    """General anisotropic edges: Placed & Castellanos' approximation stays close."""
    rng = np.random.default_rng(4)

    def omega(r):
        a = r.standard_normal((3, 3))
        return a @ a.T * 50 + np.diag(r.uniform(100, 3000, 3))

    for _ in range(5):
        exact, logdet_lw, _, _ = _random_graph(rng, 25, 12, omega)
        assert abs(3 * logdet_lw - exact) / abs(exact) < 0.1
