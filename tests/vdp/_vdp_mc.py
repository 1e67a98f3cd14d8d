"""Monte Carlo moment checks with tolerances derived from the sample size.

Every comparison is |estimate - analytic| <= z * SE + atol, where SE is the empirical
standard error of the estimate (sample sd / sqrt(N) for means; the sd of the products
d_i d_j / sqrt(N) for covariance entries), so the tolerance follows from N. SE is floored at ``floor`` (1e-8) where the samples are
(nearly) constant, e.g. a ReLU output far below zero.
"""

from __future__ import annotations

import torch
from torch import Tensor

Z = 5.0  # z-score threshold: false alarm ~6e-7 per entry under normality


def mean_zscores(samples: Tensor, mean: Tensor, floor: float = 1e-8) -> Tensor:
    """|MC mean - mean| / SE for samples (N, ...)."""
    n = samples.shape[0]
    se = samples.std(0) / n**0.5
    return (samples.mean(0) - mean).abs() / se.clamp_min(floor)


def var_zscores(samples: Tensor, var: Tensor, floor: float = 1e-8) -> Tensor:
    """|MC variance - var| / SE for samples (N, ...) (elementwise variances)."""
    n = samples.shape[0]
    d2 = (samples - samples.mean(0)).pow(2)
    se = d2.std(0) / n**0.5
    return (d2.mean(0) - var).abs() / se.clamp_min(floor)


def cov_zscores(samples: Tensor, cov: Tensor, floor: float = 1e-8) -> Tensor:
    """|MC covariance - cov| / SE for samples (N, ..., n), cov (..., n, n)."""
    n = samples.shape[0]
    d = samples - samples.mean(0)
    prod = d.unsqueeze(-1) * d.unsqueeze(-2)
    se = prod.std(0) / n**0.5
    return (prod.mean(0) - cov).abs() / se.clamp_min(floor)


def sample_gaussian(mean: Tensor, cov: Tensor, n: int, gen: torch.Generator) -> Tensor:
    """n draws of N(mean, cov), mean (..., d), cov (..., d, d): (n, ..., d)."""
    chol = torch.linalg.cholesky(cov)
    eps = torch.randn((n, *mean.shape), generator=gen, dtype=mean.dtype)
    return mean + (chol @ eps.unsqueeze(-1)).squeeze(-1)


def random_spd(*shape: int, gen: torch.Generator, scale: float = 1.0) -> Tensor:
    """Random SPD matrices (..., d, d) with eigenvalues of order ``scale``."""
    d = shape[-1]
    a = torch.randn(*shape, generator=gen, dtype=torch.float64)
    return scale * (a @ a.transpose(-1, -2) / d + 0.2 * torch.eye(d, dtype=torch.float64))
