"""ICP recovers known relative poses on simulated scans; coarse search flags ambiguity."""

import numpy as np

from activeslam.sim import BatchSimulator, SimConfig
from activeslam.slam import se2
from activeslam.slam.scan_matching import (
    LikelihoodField,
    coarse_search,
    icp,
    match_information,
    scan_normals,
    scan_points,
)
from activeslam.world import load_world


def _scans(a, b):
    w = load_world("circuit2")
    sim = BatchSimulator(w, 1, SimConfig(render_depth=False), seed=1)
    sa = sim.reset(np.array([a])).lidar[0]
    sb = sim.reset(np.array([b])).lidar[0]
    return sim.lidar.angles, sa, sb


def test_icp_recovers_relative_pose_at_a_corner():
    a, b = (3.7, -0.3, -1.2), (3.85, -0.55, -1.45)
    ang, sa, sb = _scans(a, b)
    tgt, nrm = scan_normals(sa, ang)
    truth = se2.between(a, b)
    m = icp(scan_points(sb, ang, 2), tgt, nrm, (truth[0] + 0.08, truth[1] - 0.06, truth[2] + 0.05))
    np.testing.assert_allclose(m.pose[:2], truth[:2], atol=0.02)
    assert abs(m.pose[2] - truth[2]) < 0.01
    assert m.inlier_ratio > 0.8 and m.degeneracy() > 0.05
    info = match_information(m)
    assert np.linalg.eigvalsh(info)[0] > 0


def test_coarse_search_corner_unique_corridor_ambiguous():
    a, b = (3.7, -0.3, -1.2), (3.85, -0.55, -1.45)
    ang, sa, sb = _scans(a, b)
    field = LikelihoodField(scan_normals(sa, ang)[0])
    r = coarse_search(scan_points(sb, ang, 4), field, se2.between(a, b), 0.6, 0.2)
    assert r.score > 0.6 and r.ambiguity < 0.85
    a, b = (-1.0, 0.0, 0.0), (-0.6, 0.0, 0.0)  # the top corridor, no corner in range
    ang, sa, sb = _scans(a, b)
    field = LikelihoodField(scan_normals(sa, ang)[0])
    r = coarse_search(scan_points(sb, ang, 4), field, se2.between(a, b), 0.6, 0.2)
    assert r.ambiguity > 0.85


def test_icp_with_no_points_returns_prior():
    ang = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    empty = np.full(360, np.inf, np.float32)
    tgt, nrm = scan_normals(empty, ang)
    m = icp(scan_points(empty, ang), tgt, nrm, (0.1, 0.0, 0.0))
    assert m.pose == (0.1, 0.0, 0.0) and m.n_matched == 0
