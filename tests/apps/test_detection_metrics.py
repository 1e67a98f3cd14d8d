"""Detection metrics against independent references (scipy's Mann-Whitney U, numpy quantiles,
brute-force bootstrap replicates)."""

import numpy as np
import pytest
from scipy import stats

from activeslam.apps.detection.metrics import Scores, across_networks, network_metrics
from activeslam.robustness.statistics import auroc


def _scores(seed=0, shift=0.8, epochs=6, per=30, ties=False, paired=True):
    rng = np.random.default_rng(seed)
    neg_e = np.repeat(np.arange(epochs), per)
    pos_e = neg_e if paired else np.repeat(np.arange(100, 100 + epochs - 2), per)
    neg = rng.normal(size=neg_e.size) + 0.3 * neg_e
    pos = rng.normal(loc=shift, size=pos_e.size) + 0.3 * (pos_e % 100)
    if ties:
        neg, pos = np.round(neg), np.round(pos)
    return Scores(neg, neg_e, pos, pos_e, paired)


@pytest.mark.parametrize("ties", [False, True])
def test_point_auroc_equals_mann_whitney(ties):
    sc = _scores(ties=ties)
    m = network_metrics(sc, boot=10)
    u = stats.mannwhitneyu(sc.pos, sc.neg).statistic / (sc.pos.size * sc.neg.size)
    assert m.point["auroc"] == pytest.approx(u, abs=1e-12)
    assert m.point["auroc"] == pytest.approx(auroc(sc.neg, sc.pos), abs=1e-12)


def test_reversed_direction_is_one_minus_auroc():
    sc = _scores(ties=True)
    a = network_metrics(sc, boot=5).point["auroc"]
    b = network_metrics(sc.reversed(), boot=5).point["auroc"]
    assert a + b == pytest.approx(1.0, abs=1e-12)


def test_point_rates_equal_inverted_cdf_quantiles():
    sc = _scores()
    m = network_metrics(sc, boot=5).point
    for name, fa in (("tpr_at_1", 0.01), ("tpr_at_5", 0.05)):
        thr = np.quantile(sc.neg, 1 - fa, method="inverted_cdf")
        assert m[name] == pytest.approx(np.mean(sc.pos > thr))
    thr = np.quantile(sc.pos, 0.05, method="inverted_cdf")
    assert m["fpr_at_95"] == pytest.approx(np.mean(sc.neg >= thr))


@pytest.mark.parametrize("paired", [True, False])
def test_bootstrap_replicates_equal_brute_force_resamples(paired):
    """Each replicate equals the metric recomputed on the frames of resampled epochs:
    found by searching the replicate among all brute-force recomputations of its draw."""
    sc = _scores(paired=paired, epochs=5, per=12)
    m = network_metrics(sc, boot=40, seed=3)
    rng = np.random.default_rng(3)
    ne, pe = np.unique(sc.neg_epoch), np.unique(sc.pos_epoch)
    draws_n = rng.integers(len(ne), size=(40, len(ne)))
    draws_p = draws_n if paired else rng.integers(len(pe), size=(40, len(pe)))
    for b in range(40):
        neg = np.concatenate([sc.neg[sc.neg_epoch == ne[i]] for i in draws_n[b]])
        pos = np.concatenate([sc.pos[sc.pos_epoch == pe[i]] for i in draws_p[b]])
        assert m.replicates["auroc"][b] == pytest.approx(auroc(neg, pos), abs=1e-12)
        thr = np.quantile(neg, 0.95, method="inverted_cdf")
        assert m.replicates["tpr_at_5"][b] == pytest.approx(np.mean(pos > thr), abs=1e-12)


def test_interval_covers_and_narrows_with_more_epochs():
    small = network_metrics(_scores(epochs=4), boot=400)
    large = network_metrics(_scores(epochs=24), boot=400)
    width = [
        np.subtract(*np.quantile(x.replicates["auroc"], [0.975, 0.025])) for x in (small, large)
    ]
    assert width[1] < width[0]
    lo, hi = np.quantile(large.replicates["auroc"], [0.025, 0.975])
    assert lo < large.point["auroc"] < hi


def test_across_networks_mean_and_intervals():
    nets = [network_metrics(_scores(seed=s, shift=0.5 + 0.2 * s), boot=300) for s in range(5)]
    out = across_networks(nets)
    points = np.array([n.point["auroc"] for n in nets])
    assert out["n_networks"] == 5
    assert out["auroc"] == pytest.approx(points.mean())
    half = stats.t.ppf(0.975, 4) * stats.sem(points)
    assert out["auroc_t_lo"] == pytest.approx(points.mean() - half)
    assert out["auroc_lo"] < out["auroc"] < out["auroc_hi"]
    one = across_networks(nets[:1])
    assert np.isnan(one["auroc_t_lo"]) and one["auroc_lo"] <= one["auroc"] <= one["auroc_hi"]
