"""Covariance propagation between keyframes against GTSAM's marginals of a chain."""

import gtsam
import numpy as np

from activeslam.slam import se2


def test_adjoint_matches_gtsam():
    d = (0.3, -0.2, 0.7)
    p = [0.01, 0.002, 0.001, 0.02, -0.003, 0.005]
    got = se2.cov_to_array(se2.propagate(p, d))
    ad = gtsam.Pose2(*d).inverse().AdjointMap()
    want = ad @ se2.cov_to_array(p) @ ad.T
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_chain_propagation_equals_isam2_marginal():
    rng = np.random.default_rng(0)
    prior = np.diag([1e-6, 2e-6, 1e-6])
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(), gtsam.noiseModel.Gaussian.Covariance(prior)))
    values.insert(0, gtsam.Pose2())
    pose = gtsam.Pose2()
    p = se2.cov_from_array(prior)
    delta = (0.0, 0.0, 0.0)
    dcov = [0.0] * 6
    for k in range(1, 30):
        d = (rng.uniform(0, 0.05), rng.normal(0, 0.005), rng.normal(0, 0.1))
        a = rng.standard_normal((3, 3)) * 1e-2
        q = a @ a.T + 1e-6 * np.eye(3)  # additive noise on (dx, dy, dtheta)
        # the same noise in GTSAM's right-perturbation convention
        r = np.eye(3)
        c, s = np.cos(d[2]), np.sin(d[2])
        r[:2, :2] = [[c, s], [-s, c]]
        graph.add(
            gtsam.BetweenFactorPose2(
                k - 1, k, gtsam.Pose2(*d), gtsam.noiseModel.Gaussian.Covariance(r @ q @ r.T)
            )
        )
        pose = pose.compose(gtsam.Pose2(*d))
        values.insert(k, pose)
        dcov = se2.propagate(dcov, d, se2.cov_from_array(q), q_additive=True)
        delta = se2.compose(delta, d)
    marg = gtsam.Marginals(graph, values).marginalCovariance(29)
    ours = se2.cov_to_array(se2.propagate(p, delta, dcov))
    np.testing.assert_allclose(ours, marg, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(delta, (pose.x(), pose.y(), pose.theta()), atol=1e-12)
