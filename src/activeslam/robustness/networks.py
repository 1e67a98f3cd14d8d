"""Statistics with the trained network as the unit (several training seeds per method).

An evaluation gives each network many epochs, but the claim "method A is more robust
than method B" is about the methods, so the sample is one value per network: its mean
epoch return (or retention) at a level. Intervals here are across networks:

- :func:`across_networks`: the mean over networks of each network's mean, a Student-t
  95 % interval and a percentile bootstrap across networks (:func:`scipy.stats.bootstrap`);
- :func:`retention`: per network, the return at a level over the same network's clean
  return, summarised the same way;
- :func:`method_difference`: the difference of two methods' means with a Welch t interval
  (:func:`scipy.stats.ttest_ind`, unequal variances), a bootstrap interval, an exact
  permutation test (:func:`scipy.stats.permutation_test`, all relabellings for small
  samples) and the Mann-Whitney U test (:func:`scipy.stats.mannwhitneyu`);
- :func:`paired_difference`: two settings of the *same* networks (an acting mode against
  greedy acting): the mean per-network difference with a paired t interval
  (:func:`scipy.stats.ttest_rel`), a bootstrap interval, an exact sign-flip permutation
  test and the Wilcoxon signed-rank test (:func:`scipy.stats.wilcoxon`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from activeslam.robustness.statistics import mean_ci

__all__ = [
    "AcrossNetworks",
    "MethodDifference",
    "PairedDifference",
    "across_networks",
    "method_difference",
    "paired_difference",
    "retention",
]

_BOOT = 4000


@dataclass(frozen=True)
class AcrossNetworks:
    n_networks: int
    mean: float
    ci95: tuple[float, float]
    """Student-t interval across the networks' means."""
    ci95_boot: tuple[float, float]
    """Percentile bootstrap across the networks' means."""
    network_means: tuple[float, ...]


@dataclass(frozen=True)
class MethodDifference:
    difference: float
    """mean(a) - mean(b) over networks."""
    ci95: tuple[float, float]
    """Welch t interval of the difference."""
    ci95_boot: tuple[float, float]
    p_permutation: float
    """Two-sided permutation test of the difference of means."""
    p_mannwhitney: float
    """Two-sided Mann-Whitney U test."""


@dataclass(frozen=True)
class PairedDifference:
    n_networks: int
    difference: float
    """Mean over networks of a - b (each network under both settings)."""
    ci95: tuple[float, float]
    """Paired t interval of the mean difference."""
    ci95_boot: tuple[float, float]
    """Percentile bootstrap of the mean difference, resampling networks."""
    p_permutation: float
    """Two-sided sign-flip permutation test (all 2^n flips for small n)."""
    p_wilcoxon: float
    """Two-sided Wilcoxon signed-rank test."""


def _boot(samples: Sequence[np.ndarray], statistic, seed: int) -> tuple[float, float]:
    if min(len(s) for s in samples) < 2:
        return math.nan, math.nan
    res = stats.bootstrap(tuple(samples), statistic, n_resamples=_BOOT, method="percentile",
                          rng=np.random.default_rng(seed))  # fmt: skip
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def across_networks(network_means: Sequence[float], seed: int = 0) -> AcrossNetworks:
    """Summary of one value per network (non-finite values dropped)."""
    x = np.asarray([v for v in network_means if math.isfinite(v)], dtype=np.float64)
    m, lo, hi = mean_ci(x)
    return AcrossNetworks(int(x.size), m, (lo, hi), _boot([x], np.mean, seed), tuple(x.tolist()))


def retention(level_means: Sequence[float], clean_means: Sequence[float], seed: int = 0):
    """Per network: mean return at a level / the same network's clean mean return."""
    ratios = [a / c if c != 0 else math.nan for a, c in zip(level_means, clean_means, strict=True)]
    return across_networks(ratios, seed)


def method_difference(a: Sequence[float], b: Sequence[float], seed: int = 0) -> MethodDifference:
    """Method A's network means against method B's (independent samples)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    diff = float(x.mean() - y.mean())
    nan2 = (math.nan, math.nan)
    if x.size < 2 or y.size < 2:
        return MethodDifference(diff, nan2, nan2, math.nan, math.nan)
    ci = stats.ttest_ind(x, y, equal_var=False).confidence_interval(0.95)
    perm = stats.permutation_test(
        (x, y), lambda u, v: np.mean(u) - np.mean(v), permutation_type="independent",
        n_resamples=20_000, rng=np.random.default_rng(seed),
    )  # fmt: skip
    boot = _boot([x, y], lambda u, v: np.mean(u) - np.mean(v), seed)
    p_mw = float(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)
    return MethodDifference(diff, (float(ci.low), float(ci.high)), boot, float(perm.pvalue), p_mw)


def paired_difference(a: Sequence[float], b: Sequence[float], seed: int = 0) -> PairedDifference:
    """The same networks under settings A and B: statistics of the differences a_i - b_i
    (pairs with a non-finite member dropped)."""
    pairs = [(x, y) for x, y in zip(a, b, strict=True) if math.isfinite(x) and math.isfinite(y)]
    x = np.asarray([p[0] for p in pairs], dtype=np.float64)
    y = np.asarray([p[1] for p in pairs], dtype=np.float64)
    d = x - y
    diff = float(d.mean()) if d.size else math.nan
    nan2 = (math.nan, math.nan)
    if d.size < 2:
        return PairedDifference(int(d.size), diff, nan2, nan2, math.nan, math.nan)
    if np.all(d == d[0]):  # no spread: t and rank tests are undefined
        p = 1.0 if d[0] == 0 else math.nan
        return PairedDifference(int(d.size), diff, (diff, diff), (diff, diff), p, p)
    ci = stats.ttest_rel(x, y).confidence_interval(0.95)
    perm = stats.permutation_test(
        (x, y), lambda u, v: np.mean(u - v), permutation_type="samples",
        n_resamples=20_000, rng=np.random.default_rng(seed),
    )  # fmt: skip
    p_w = float(stats.wilcoxon(x, y, alternative="two-sided").pvalue)
    return PairedDifference(int(d.size), diff, (float(ci.low), float(ci.high)),
                            _boot([d], np.mean, seed), float(perm.pvalue), p_w)  # fmt: skip
