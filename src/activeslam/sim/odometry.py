"""Noisy wheel odometry: the odometry motion model (Probabilistic Robotics, table 5.6).

A motion from pose a to pose b is decomposed into ``rot1, trans, rot2``; each gets
zero-mean Gaussian noise of variance

- rot1: ``a1 rot1^2 + a2 trans^2``
- trans: ``a3 trans^2 + a4 (rot1^2 + rot2^2)``
- rot2: ``a1 rot2^2 + a2 trans^2``

(the squared form of the 2nd printing). The noisy increment is integrated into
the odometry pose. Its covariance in the (x, y, theta) order of the body frame of
the start pose (GTSAM Pose2 tangent order) is ``J M J^T`` with ``J`` the Jacobian
of ``(trans cos rot1, trans sin rot1, rot1 + rot2)``. The noise is drawn per
control step, so its size depends on ``dt``; the defaults are for dt = 0.2 s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "OdometryConfig",
    "decompose",
    "compose_increment",
    "increment_covariance",
    "relative_pose",
]


@dataclass(frozen=True)
class OdometryConfig:
    """Odometry noise (Probabilistic Robotics alphas)."""

    alpha1: float = 0.1
    """Rotation noise from rotation [rad^2/rad^2]."""
    alpha2: float = 0.1
    """Rotation noise from translation [rad^2/m^2]."""
    alpha3: float = 0.05
    """Translation noise from translation [m^2/m^2]."""
    alpha4: float = 0.05
    """Translation noise from rotation [m^2/rad^2]."""
    min_var: float = 1e-10
    """Variance floor keeping the increment covariance positive definite."""

    @property
    def alphas(self) -> tuple[float, float, float, float]:
        return (self.alpha1, self.alpha2, self.alpha3, self.alpha4)


def _wrap(a):
    a = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(a == -np.pi, np.pi, a)


def relative_pose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose b in the frame of pose a (both (N, 3)); GTSAM's ``a.between(b)``."""
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.stack([c * dx + s * dy, -s * dx + c * dy, _wrap(b[:, 2] - a[:, 2])], axis=1)


def decompose(a: np.ndarray, b: np.ndarray):
    """(rot1, trans, rot2) of the motion a -> b (Probabilistic Robotics table 5.6)."""
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    trans = np.hypot(dx, dy)
    rot1 = np.where(trans > 1e-9, _wrap(np.arctan2(dy, dx) - a[:, 2]), 0.0)
    rot2 = _wrap(b[:, 2] - a[:, 2] - rot1)
    return rot1, trans, rot2


def compose_increment(pose: np.ndarray, rot1, trans, rot2) -> np.ndarray:
    """Apply a (rot1, trans, rot2) motion to poses (N, 3)."""
    th = pose[:, 2] + rot1
    return np.stack(
        [
            pose[:, 0] + trans * np.cos(th),
            pose[:, 1] + trans * np.sin(th),
            _wrap(pose[:, 2] + rot1 + rot2),
        ],
        axis=1,
    )


def motion_variances(rot1, trans, rot2, cfg: OdometryConfig):
    """Variances of (rot1, trans, rot2) under the motion model."""
    a1, a2, a3, a4 = cfg.alphas
    v1 = a1 * rot1**2 + a2 * trans**2
    vt = a3 * trans**2 + a4 * (rot1**2 + rot2**2)
    v2 = a1 * rot2**2 + a2 * trans**2
    return v1, vt, v2


def increment_covariance(rot1, trans, rot2, cfg: OdometryConfig) -> np.ndarray:
    """(N, 3, 3) covariance of the body-frame increment, order (x, y, theta)."""
    rot1, trans, rot2 = (np.asarray(v, dtype=np.float64) for v in (rot1, trans, rot2))
    v1, vt, v2 = motion_variances(rot1, trans, rot2, cfg)
    c, s = np.cos(rot1), np.sin(rot1)
    n = rot1.shape[0]
    J = np.zeros((n, 3, 3))
    J[:, 0, 0], J[:, 0, 1] = -trans * s, c
    J[:, 1, 0], J[:, 1, 1] = trans * c, s
    J[:, 2, 0], J[:, 2, 2] = 1.0, 1.0
    M = np.zeros((n, 3, 3))
    M[:, 0, 0], M[:, 1, 1], M[:, 2, 2] = v1, vt, v2
    cov = J @ M @ np.transpose(J, (0, 2, 1))
    return cov + cfg.min_var * np.eye(3)
