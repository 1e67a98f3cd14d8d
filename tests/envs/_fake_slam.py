"""TEMPORARY test double of activeslam.slam (dead reckoning), until the real SLAM lands."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeslam.world import OccupancyMap


@dataclass(frozen=True)
class SlamConfig:
    keyframe_distance: float = 0.25
    keyframe_angle: float = 0.3
    use_icp: bool = True
    loop_closure: bool = True
    criterion: str = "d_opt"
    graph_criterion: bool = False
    map_resolution: float = 0.05


@dataclass
class SlamEstimate:
    pose: np.ndarray
    covariance: np.ndarray
    uncertainty: float
    keyframe: bool
    loop_closure: bool


def _compose(p, d):
    c, s = np.cos(p[2]), np.sin(p[2])
    th = np.mod(p[2] + d[2] + np.pi, 2 * np.pi) - np.pi
    return np.array([p[0] + c * d[0] - s * d[1], p[1] + s * d[0] + c * d[1], th])


class ActiveSlam:
    def __init__(self, config, beam_angles, range_max, map_bounds=None):
        self.config = config
        self.beam_angles = beam_angles
        self.range_max = range_max

    def reset(self, pose, scan=None, prior_sigma=(1e-3, 1e-3, 1e-3)):
        self.pose = np.asarray(pose, dtype=np.float64).copy()
        self.covariance = np.diag(np.square(prior_sigma)).astype(np.float64)
        self._kf = [self.pose.copy()]
        self._last = self.pose.copy()

    def update(self, odom_delta, odom_cov, scan):
        c, s = np.cos(self.pose[2]), np.sin(self.pose[2])
        dx, dy = odom_delta[0], odom_delta[1]
        F = np.array([[1, 0, -s * dx - c * dy], [0, 1, c * dx - s * dy], [0, 0, 1.0]])
        G = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        self.pose = _compose(self.pose, odom_delta)
        self.covariance = F @ self.covariance @ F.T + G @ odom_cov @ G.T
        d = self.pose - self._last
        kf = bool(np.hypot(d[0], d[1]) > self.config.keyframe_distance or abs(d[2]) > 0.3)
        if kf:
            self._kf.append(self.pose.copy())
            self._last = self.pose.copy()
        return SlamEstimate(self.pose.copy(), self.covariance.copy(), self.uncertainty(), kf, False)

    def uncertainty(self):
        return float(np.exp(np.mean(np.log(np.linalg.eigvalsh(self.covariance)))))

    @property
    def n_keyframes(self):
        return len(self._kf)

    @property
    def n_loop_closures(self):
        return 0

    def trajectory(self):
        return np.array(self._kf)

    def occupancy_map(self):
        return OccupancyMap(np.full((10, 10), -1, np.int8), 0.05, (0.0, 0.0, 0.0))

    def coverage(self, world):
        return 0.01 * len(self._kf)


def install() -> None:
    """Put the double into activeslam.slam if the real one is missing."""
    import activeslam.slam as slam

    import os

    if not hasattr(slam, "ActiveSlam") or os.environ.get("ACTIVESLAM_FAKE_SLAM"):
        slam.ActiveSlam = ActiveSlam
        slam.SlamConfig = SlamConfig
        slam.SlamEstimate = SlamEstimate
