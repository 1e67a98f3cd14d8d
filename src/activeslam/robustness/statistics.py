"""Statistics of evaluation samples: summaries with confidence intervals, AUROC, detection rate.

- :func:`summarize`: max and mean (the thesis's "Max" and "Avg" rows), median, std and
  95% confidence intervals of the mean: Student t (``ci95``) and a seeded
  percentile bootstrap (``ci95_boot``);
- :func:`mean_ci`: the t interval of a few values (e.g. one statistic over seeds);
- :func:`auroc`: area under the ROC curve by the rank-sum (Mann-Whitney U) identity,
  ``AUROC = (R_pos - n_pos (n_pos + 1) / 2) / (n_pos n_neg)`` with mid-ranks for ties,
  i.e. P(score_pos > score_neg) + 0.5 P(tie);
- :func:`detection_at_false_alarm`: the positive rate above the negatives' (1 - fa) quantile.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["summarize", "mean_ci", "auroc", "detection_at_false_alarm", "rankdata"]

_BOOT = 2000


def _t_quantile(df: int, q: float = 0.975) -> float:
    try:
        from scipy.stats import t

        return float(t.ppf(q, df))
    except ImportError:  # pragma: no cover - scipy ships with the slam extra
        return 1.96


def mean_ci(values, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, lo, hi) of the Student-t interval; (mean, nan, nan) for fewer than 2 values."""
    x = np.asarray([v for v in np.ravel(values) if np.isfinite(v)], dtype=np.float64)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    m = float(x.mean())
    if x.size < 2:
        return m, math.nan, math.nan
    half = _t_quantile(x.size - 1, 0.5 + level / 2) * float(x.std(ddof=1)) / math.sqrt(x.size)
    return m, m - half, m + half


def summarize(values, seed: int = 0) -> dict[str, float | int | list[float]]:
    """Max, mean, median, std, min, n and 95% CIs (t and bootstrap) of ``values``."""
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        nan = math.nan
        return {"n": 0, "max": nan, "mean": nan, "median": nan, "std": nan, "min": nan,
                "ci95": [nan, nan], "ci95_boot": [nan, nan]}  # fmt: skip
    m, lo, hi = mean_ci(x)
    if x.size >= 2:
        rng = np.random.default_rng(seed)
        boot = x[rng.integers(0, x.size, (_BOOT, x.size))].mean(1)
        blo, bhi = (float(v) for v in np.quantile(boot, [0.025, 0.975]))
    else:
        blo = bhi = math.nan
    return {
        "n": int(x.size),
        "max": float(x.max()),
        "mean": m,
        "median": float(np.median(x)),
        "std": float(x.std(ddof=1)) if x.size > 1 else 0.0,
        "min": float(x.min()),
        "ci95": [lo, hi],
        "ci95_boot": [blo, bhi],
    }


def rankdata(x: np.ndarray) -> np.ndarray:
    """1-based ranks with ties given their mid-rank (as ``scipy.stats.rankdata``)."""
    x = np.asarray(x).ravel()
    order = np.argsort(x, kind="mergesort")
    xs = x[order]
    # boundaries of runs of equal values
    start = np.r_[True, xs[1:] != xs[:-1]]
    run_id = np.cumsum(start) - 1
    first = np.flatnonzero(start)
    last = np.r_[first[1:], xs.size] - 1
    mid = 0.5 * (first + last) + 1.0
    ranks = np.empty(x.size, dtype=np.float64)
    ranks[order] = mid[run_id]
    return ranks


def auroc(negatives, positives) -> float:
    """P(pos > neg) + 0.5 P(pos == neg): the ROC area of ``score > threshold`` flags positives."""
    neg = np.asarray(negatives, dtype=np.float64).ravel()
    pos = np.asarray(positives, dtype=np.float64).ravel()
    n0, n1 = neg.size, pos.size
    if n0 == 0 or n1 == 0:
        return math.nan
    ranks = rankdata(np.concatenate([neg, pos]))
    r_pos = float(ranks[n0:].sum())
    return (r_pos - n1 * (n1 + 1) / 2.0) / (n0 * n1)


def detection_at_false_alarm(negatives, positives, false_alarm: float = 0.01) -> dict[str, float]:
    """Threshold at the negatives' ``1 - false_alarm`` quantile; the positives flagged above it."""
    neg = np.asarray(negatives, dtype=np.float64).ravel()
    pos = np.asarray(positives, dtype=np.float64).ravel()
    if neg.size == 0 or pos.size == 0:
        return {"threshold": math.nan, "detection": math.nan, "false_alarm": math.nan}
    thr = float(np.quantile(neg, 1.0 - false_alarm))
    return {
        "threshold": thr,
        "detection": float(np.mean(pos > thr)),
        "false_alarm": float(np.mean(neg > thr)),
    }
