"""Graph SLAM for active SLAM: keyframes, ICP, loop closures, iSAM2, map, criteria, metrics.

The exploration reward (thesis eq 3.6) uses :meth:`ActiveSlam.uncertainty`, the
D-opt (eq 2.1) of the current pose covariance in (x, y, theta) order.
"""

from activeslam.slam.active_slam import ActiveSlam, SlamConfig, SlamEstimate
from activeslam.slam.optimality import (
    CRITERIA,
    a_opt,
    criterion,
    d_opt,
    e_opt,
    graph_d_opt,
    t_opt,
    weighted_laplacian,
)

__all__ = [
    "CRITERIA",
    "ActiveSlam",
    "SlamConfig",
    "SlamEstimate",
    "a_opt",
    "criterion",
    "d_opt",
    "e_opt",
    "graph_d_opt",
    "t_opt",
    "weighted_laplacian",
]
