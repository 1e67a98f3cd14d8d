"""SE(2) on plain floats: composition, inverse, adjoint, covariance propagation.

Poses are (x, y, theta). Covariances are in GTSAM's Pose2 convention: tangent
order (x, y, theta), perturbation on the *right* (body frame):
``T_noisy = T * Exp(xi)``, ``xi ~ N(0, Sigma)``. Plain floats because numpy's
overhead on 3x3 arrays dominates at this size (the per-step path must be tiny).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "wrap",
    "compose",
    "between",
    "inverse",
    "propagate",
    "Cov",
    "cov_to_array",
    "cov_from_array",
    "body_to_world_cov",
]

Cov = list
"""A symmetric 3x3 covariance as 6 floats: [xx, xy, xt, yy, yt, tt]."""

_TWO_PI = 2.0 * math.pi


def wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    a = math.fmod(a + math.pi, _TWO_PI)
    if a <= 0.0:
        a += _TWO_PI
    return a - math.pi


def compose(a, b) -> tuple[float, float, float]:
    """``a * b``: pose b (in a's frame) expressed in a's parent frame."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2]))


def inverse(a) -> tuple[float, float, float]:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2]))


def between(a, b) -> tuple[float, float, float]:
    """``a^-1 * b``: pose b in the frame of a (GTSAM ``a.between(b)``)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    dx, dy = b[0] - a[0], b[1] - a[1]
    return (c * dx + s * dy, -s * dx + c * dy, wrap(b[2] - a[2]))


def cov_to_array(p: Cov) -> np.ndarray:
    xx, xy, xt, yy, yt, tt = p
    return np.array([[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]])


def cov_from_array(m: np.ndarray) -> Cov:
    m = np.asarray(m, dtype=np.float64)
    return [
        float(m[0, 0]),
        float(0.5 * (m[0, 1] + m[1, 0])),
        float(0.5 * (m[0, 2] + m[2, 0])),
        float(m[1, 1]),
        float(0.5 * (m[1, 2] + m[2, 1])),
        float(m[2, 2]),
    ]


def propagate(p: Cov, d, q: Cov | None = None, q_additive: bool = False) -> Cov:
    """Covariance of ``T * d * Exp(eta)`` from ``T``'s covariance ``p`` (right perturbation).

    ``T Exp(xi) d = T d Exp(Ad(d^-1) xi)``, so the new covariance is
    ``A p A^T + Q`` with ``A = Ad(d^-1)``. ``q`` is the covariance of the
    increment's noise: in the right-perturbation convention (``q_additive``
    False), or of additive noise on the vector (dx, dy, dtheta) (``q_additive``
    True: the simulator's ``odom_cov``), mapped by ``R(dtheta)^T`` on (x, y).
    """
    # Ad(d^-1) = [[c, s, sy], [-s, c, sx], [0, 0, 1]] with (c, s) of d's angle and
    # (sx, sy) = the translation of d^-1 mapped by Pose2's adjoint formula.
    c, s = math.cos(d[2]), math.sin(d[2])
    ix, iy = -c * d[0] - s * d[1], s * d[0] - c * d[1]  # translation of d^-1
    # Ad(T) for T=(R(phi), t) = [[R, (t_y, -t_x)^T], [0, 1]]; phi = -theta_d
    a00, a01, a02 = c, s, iy
    a10, a11, a12 = -s, c, -ix
    xx, xy, xt, yy, yt, tt = p
    # M = A P (rows of A times P)
    m00 = a00 * xx + a01 * xy + a02 * xt
    m01 = a00 * xy + a01 * yy + a02 * yt
    m02 = a00 * xt + a01 * yt + a02 * tt
    m10 = a10 * xx + a11 * xy + a12 * xt
    m11 = a10 * xy + a11 * yy + a12 * yt
    m12 = a10 * xt + a11 * yt + a12 * tt
    # third row of A is (0, 0, 1): row 2 of M = (xt, yt, tt)
    nxx = m00 * a00 + m01 * a01 + m02 * a02
    nxy = m00 * a10 + m01 * a11 + m02 * a12
    nxt = m02
    nyy = m10 * a10 + m11 * a11 + m12 * a12
    nyt = m12
    ntt = tt
    if q is not None:
        qxx, qxy, qxt, qyy, qyt, qtt = q
        if q_additive:
            # xi_xy = R(dtheta)^T eps_xy
            r00, r01, r10, r11 = c, s, -s, c
            t00 = r00 * qxx + r01 * qxy
            t01 = r00 * qxy + r01 * qyy
            t10 = r10 * qxx + r11 * qxy
            t11 = r10 * qxy + r11 * qyy
            qxx, qxy, qyy = t00 * r00 + t01 * r01, t00 * r10 + t01 * r11, t10 * r10 + t11 * r11
            qxt, qyt = r00 * qxt + r01 * qyt, r10 * qxt + r11 * qyt
        nxx += qxx
        nxy += qxy
        nxt += qxt
        nyy += qyy
        nyt += qyt
        ntt += qtt
    return [nxx, nxy, nxt, nyy, nyt, ntt]


def body_to_world_cov(cov: np.ndarray, theta: float) -> np.ndarray:
    """Rotate a body-frame (x, y, theta) covariance into the world frame (first order)."""
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return R @ np.asarray(cov) @ R.T
