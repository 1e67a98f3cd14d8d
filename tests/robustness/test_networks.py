"""Across-network statistics against brute-force and closed-form references."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from activeslam.robustness.networks import (
    across_networks,
    method_difference,
    paired_difference,
    retention,
)


def test_across_networks_is_the_t_interval_of_the_network_means():
    means = [2400.0, 2510.0, 1980.0, 2300.0, 2600.0]
    s = across_networks(means)
    x = np.asarray(means)
    half = stats.t.ppf(0.975, 4) * x.std(ddof=1) / math.sqrt(5)
    assert s.mean == pytest.approx(x.mean()) and s.n_networks == 5
    assert s.ci95 == pytest.approx((x.mean() - half, x.mean() + half))
    lo, hi = s.ci95_boot
    assert x.min() <= lo < x.mean() < hi <= x.max()
    assert across_networks([1.0, math.nan, 3.0]).n_networks == 2


def test_retention_is_per_network():
    r = retention([50.0, 90.0], [100.0, 100.0])
    assert r.network_means == (0.5, 0.9) and r.mean == pytest.approx(0.7)


def test_welch_interval_matches_its_formula():
    a, b = [10.0, 12.0, 11.5, 13.0, 9.5], [8.0, 9.0, 7.5, 10.5, 8.5]
    d = method_difference(a, b)
    x, y = np.asarray(a), np.asarray(b)
    va, vb = x.var(ddof=1) / 5, y.var(ddof=1) / 5
    df = (va + vb) ** 2 / (va**2 / 4 + vb**2 / 4)
    half = stats.t.ppf(0.975, df) * math.sqrt(va + vb)
    assert d.difference == pytest.approx(x.mean() - y.mean())
    assert d.ci95 == pytest.approx((d.difference - half, d.difference + half))


def test_permutation_p_value_is_the_exact_enumeration():
    a, b = [3.1, 2.9, 3.5, 3.3], [2.0, 2.6, 3.0, 2.2]
    pooled = np.asarray(a + b)
    observed = abs(np.mean(a) - np.mean(b))
    count = total = 0
    for idx in itertools.combinations(range(8), 4):
        mask = np.zeros(8, bool)
        mask[list(idx)] = True
        count += abs(pooled[mask].mean() - pooled[~mask].mean()) >= observed - 1e-12
        total += 1
    assert method_difference(a, b).p_permutation == pytest.approx(count / total)
    # no difference at all: nothing is significant
    assert method_difference([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]).p_permutation == pytest.approx(1.0)


def test_too_few_networks_give_nan_intervals():
    d = method_difference([1.0], [2.0, 3.0])
    assert d.difference == -1.5 and math.isnan(d.ci95[0]) and math.isnan(d.p_permutation)


def test_paired_interval_is_the_t_interval_of_the_differences():
    a, b = [10.0, 12.0, 11.5, 13.0, 9.5], [8.0, 11.0, 9.5, 12.5, 8.5]
    d = paired_difference(a, b)
    x = np.subtract(a, b)
    half = stats.t.ppf(0.975, 4) * x.std(ddof=1) / math.sqrt(5)
    assert d.n_networks == 5 and d.difference == pytest.approx(x.mean())
    assert d.ci95 == pytest.approx((x.mean() - half, x.mean() + half))
    assert x.min() <= d.ci95_boot[0] < x.mean() < d.ci95_boot[1] <= x.max()


def test_paired_sign_flip_p_value_is_the_exact_enumeration():
    a, b = [3.1, 2.9, 3.5, 3.3, 2.0], [2.0, 2.6, 3.0, 3.4, 1.1]
    x = np.subtract(a, b)
    flips = [abs(np.mean(x * np.array(s))) >= abs(x.mean()) - 1e-12
             for s in itertools.product((1, -1), repeat=5)]  # fmt: skip
    d = paired_difference(a, b)
    assert d.p_permutation == pytest.approx(np.mean(flips))
    assert d.p_wilcoxon == pytest.approx(stats.wilcoxon(a, b).pvalue)


def test_paired_difference_edge_cases():
    same = paired_difference([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    assert same.difference == 0.0 and same.p_permutation == 1.0 and same.ci95 == (0.0, 0.0)
    nan = paired_difference([1.0, math.nan, 4.0], [0.0, 2.0, 1.0])
    assert nan.n_networks == 2 and nan.difference == pytest.approx(2.0)
    one = paired_difference([1.0], [2.0])
    assert one.difference == -1.0 and math.isnan(one.ci95[0]) and math.isnan(one.p_wilcoxon)
