"""Optimality criteria (theory of optimal experimental design) of a covariance.

Thesis section 2.2 (after Carrillo et al. 2012 and Placed & Castellanos 2022):
for a covariance ``Sigma`` of size ``l`` with eigenvalues ``lambda_k``,

- T-opt: the arithmetic mean of the eigenvalues, ``trace(Sigma) / l`` ("average variance");
- A-opt: the harmonic mean, ``l / sum_k 1/lambda_k`` ("harmonic average");
- D-opt: the geometric mean, ``exp(mean_k log lambda_k)`` (thesis eq 2.1);
- E-opt: the largest eigenvalue (the worst direction).

All are "smaller is more certain". Each function accepts one matrix ``(n, n)`` or
a batch ``(..., n, n)`` and floors the eigenvalues at ``floor`` (a singular or
slightly indefinite covariance from round-off gives finite values, never NaN).

The thesis reward uses D-opt of the 3x3 pose covariance in (x, y, theta) order,
whose entries mix m^2 and rad^2: the value depends on the units (metres vs
radians), as in the thesis. The criteria are invariant to rotating the
covariance's frame (world vs body), so either convention gives the same value.

The graph criterion (Placed & Castellanos 2022, section IV): for a pose graph
with edges ``(i, j, Omega_k)`` weight each edge ``w_k = det(Omega_k)^(1/l)`` and
form the weighted Laplacian; the *reduced* one ``L~_w`` grounds the anchored
node(s) (here: a prior is an edge to a fixed ground node, which is removed).
Then ``log det(FIM) ~ l * log det(L~_w)``, and the graph's D-opt (information
form, larger is better) is ``exp(log det(L~_w) / n)`` with ``n`` the size of
``L~_w``. For edges whose information is ``diag(tau_p, tau_p, tau_theta)`` with
one ratio ``tau_p / tau_theta`` over the graph, ``l * log det(L~_w)`` equals
Khosoussi et al.'s lower bound ``2 log det(L~_p) + log det(L~_theta)``
(Khosoussi, Huang, Dissanayake 2014; IJRR 2019), and the exact log-determinant
of the FIM lies between that and ``2 log det(L~_p) + log det(L~_theta + C)``
with ``C`` the PSD lever-arm term (tested on random graphs).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CRITERIA",
    "t_opt",
    "a_opt",
    "d_opt",
    "e_opt",
    "criterion",
    "weighted_laplacian",
    "graph_log_det",
    "graph_d_opt",
]

DEFAULT_FLOOR = 1e-12
"""Default eigenvalue floor (variance units, e.g. m^2 or rad^2)."""


def _eig(cov, floor: float) -> np.ndarray:
    c = np.asarray(cov, dtype=np.float64)
    if c.ndim < 2 or c.shape[-1] != c.shape[-2]:
        raise ValueError(f"expected a square matrix or a batch (..., n, n), got {c.shape}")
    c = 0.5 * (c + np.swapaxes(c, -1, -2))
    lam = np.linalg.eigvalsh(c)
    lam = np.where(np.isfinite(lam), lam, np.inf)
    return np.maximum(lam, floor)


def _out(x):
    return float(x) if np.ndim(x) == 0 else x


def t_opt(cov, floor: float = DEFAULT_FLOOR):
    """T-optimality: mean eigenvalue ``trace(Sigma)/l`` (average variance)."""
    return _out(np.mean(_eig(cov, floor), axis=-1))


def a_opt(cov, floor: float = DEFAULT_FLOOR):
    """A-optimality: harmonic mean of the eigenvalues, ``l / sum 1/lambda_k``."""
    lam = _eig(cov, floor)
    return _out(lam.shape[-1] / np.sum(1.0 / lam, axis=-1))


def d_opt(cov, floor: float = DEFAULT_FLOOR):
    """D-optimality, thesis eq 2.1: ``exp(mean_k log lambda_k)`` = ``det(Sigma)^(1/l)``."""
    return _out(np.exp(np.mean(np.log(_eig(cov, floor)), axis=-1)))


def e_opt(cov, floor: float = DEFAULT_FLOOR):
    """E-optimality: the largest eigenvalue of the covariance (worst direction)."""
    return _out(np.max(_eig(cov, floor), axis=-1))


CRITERIA = {"t_opt": t_opt, "a_opt": a_opt, "d_opt": d_opt, "e_opt": e_opt}
"""The criteria by name (``SlamConfig.criterion``)."""


def criterion(name: str):
    """The criterion function called ``name`` (one of :data:`CRITERIA`)."""
    try:
        return CRITERIA[name]
    except KeyError:
        raise ValueError(f"unknown criterion {name!r}; valid: {sorted(CRITERIA)}") from None


# ---------------------------------------------------------------- graph criterion
def weighted_laplacian(
    n_nodes: int,
    edges,
    priors=(),
    dim: int = 3,
) -> np.ndarray:
    """Reduced weighted Laplacian ``L~_w`` (n_nodes x n_nodes) of a pose graph.

    Args:
        n_nodes: number of pose nodes.
        edges: iterable of ``(i, j, Omega)`` relative-pose factors (Omega: information).
        priors: iterable of ``(i, Omega)`` unary factors: edges to a fixed ground
            node, which the reduction removes (Placed & Castellanos 2022: the
            anchored node is dropped). Without priors the result is singular.
        dim: the pose dimension ``l`` (3 for SE(2)).

    Edge weight: ``det(Omega)^(1/dim)`` (Placed & Castellanos 2022).
    """
    L = np.zeros((n_nodes, n_nodes))
    for i, j, om in edges:
        w = _det_root(om, dim)
        L[i, i] += w
        L[j, j] += w
        L[i, j] -= w
        L[j, i] -= w
    for i, om in priors:
        L[i, i] += _det_root(om, dim)
    return L


def _det_root(om, dim: int) -> float:
    sign, logdet = np.linalg.slogdet(np.asarray(om, dtype=np.float64))
    if sign <= 0:
        raise ValueError("an information matrix must be positive definite")
    return float(np.exp(logdet / dim))


def graph_log_det(L: np.ndarray) -> float:
    """``log det`` of a reduced Laplacian by Cholesky; ``-inf`` if it is singular."""
    if L.size == 0:
        return 0.0
    try:
        chol = np.linalg.cholesky(L)
    except np.linalg.LinAlgError:
        return -np.inf
    return float(2.0 * np.sum(np.log(np.diag(chol))))


def graph_d_opt(L: np.ndarray) -> float:
    """Graph D-opt (information form, larger = more certain): ``exp(log det(L~_w)/n)``."""
    n = L.shape[0]
    return float(np.exp(graph_log_det(L) / max(n, 1)))
