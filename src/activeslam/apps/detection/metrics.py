"""Detection metrics of a per-frame signal, with intervals by epoch and across networks.

A detector flags a frame when its score exceeds a threshold. Negatives are clean
frames, positives shifted ones; a score of ``-signal`` is the reversed direction.

- AUROC: P(pos > neg) + 0.5 P(pos == neg) (the Mann-Whitney U over n_pos n_neg);
- ``tpr_at_1``, ``tpr_at_5``: the positives above the negatives' 99 % (95 %) quantile;
- ``fpr_at_95``: the negatives at or above the positives' 5 % quantile (the threshold
  that flags 95 % of the positives).

Frames come in epochs (one spawn each). The interval of one network resamples its
epochs with replacement (a cluster bootstrap; Field & Welsh 2007); negatives and
positives of the same epoch are drawn together when they are paired. Across networks
the bootstrap first resamples networks, then epochs within each (a two-stage bootstrap;
Davison & Hinkley 1997, sec. 3.8). The AUROC of a resample is exact and cheap: the
pair counts of every (negative epoch, positive epoch) are computed once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from activeslam.robustness.statistics import mean_ci

__all__ = ["METRICS", "Scores", "NetworkMetrics", "network_metrics", "across_networks"]

METRICS = ("auroc", "tpr_at_1", "tpr_at_5", "fpr_at_95")


@dataclass(frozen=True)
class Scores:
    """One network's scores: negatives and positives with the epoch of each frame."""

    neg: np.ndarray
    neg_epoch: np.ndarray
    pos: np.ndarray
    pos_epoch: np.ndarray
    paired: bool = True
    """Negatives and positives share epochs (resampled together)."""

    def reversed(self) -> Scores:
        return Scores(-self.neg, self.neg_epoch, -self.pos, self.pos_epoch, self.paired)


def _epoch_index(epochs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ids, inverse = np.unique(epochs, return_inverse=True)
    return ids, inverse


def _pair_counts(neg, neg_e, n_ne, pos, pos_e, n_pe) -> np.ndarray:
    """(n_ne, n_pe): sum over pairs of [pos > neg] + 0.5 [pos == neg] per epoch pair."""
    u = np.zeros((n_ne, n_pe))
    for i in range(n_ne):
        s = np.sort(neg[neg_e == i])
        below = np.searchsorted(s, pos, side="left")
        tie = np.searchsorted(s, pos, side="right") - below
        u[i] = np.bincount(pos_e, weights=below + 0.5 * tie, minlength=n_pe)
    return u


def _weighted_quantile(sorted_x, sorted_w, q) -> np.ndarray:
    """(B,) the q-quantile of ``sorted_x`` under each row of weights ``sorted_w`` (B, n)."""
    cum = np.cumsum(sorted_w, axis=1)
    idx = (cum >= q * cum[:, -1:] - 1e-9).argmax(axis=1)
    return sorted_x[idx]


@dataclass
class NetworkMetrics:
    """Point estimates and epoch-bootstrap replicates (B,) of each metric, one network."""

    point: dict[str, float]
    replicates: dict[str, np.ndarray]
    n_neg: int
    n_pos: int


def _rates(scores: Scores, wn, wp, ne, pe) -> dict[str, np.ndarray]:
    """The threshold metrics for each row of frame weights (B, n_neg) and (B, n_pos)."""
    on, op = np.argsort(scores.neg, kind="stable"), np.argsort(scores.pos, kind="stable")
    sn, sp = scores.neg[on], scores.pos[op]
    wn_s, wp_s = wn[:, ne][:, on], wp[:, pe][:, op]
    out = {}
    for name, fa in (("tpr_at_1", 0.01), ("tpr_at_5", 0.05)):
        thr = _weighted_quantile(sn, wn_s, 1.0 - fa)
        above = sp[None, :] > thr[:, None]
        out[name] = (wp_s * above).sum(1) / wp_s.sum(1)
    thr = _weighted_quantile(sp, wp_s, 0.05)
    at_or_above = sn[None, :] >= thr[:, None]
    out["fpr_at_95"] = (wn_s * at_or_above).sum(1) / wn_s.sum(1)
    return out


def network_metrics(scores: Scores, boot: int = 500, seed: int = 0) -> NetworkMetrics:
    """Point metrics (row 0: all epochs once) and ``boot`` epoch-bootstrap replicates."""
    neg_ids, ne = _epoch_index(scores.neg_epoch)
    pos_ids, pe = _epoch_index(scores.pos_epoch)
    rng = np.random.default_rng(seed)
    draws_n = rng.integers(len(neg_ids), size=(boot, len(neg_ids)))
    wn = np.vstack(
        [np.ones(len(neg_ids))] + [np.bincount(d, minlength=len(neg_ids)) for d in draws_n]
    )
    if scores.paired and np.array_equal(neg_ids, pos_ids):
        wp = wn
    else:
        draws_p = rng.integers(len(pos_ids), size=(boot, len(pos_ids)))
        wp = np.vstack(
            [np.ones(len(pos_ids))] + [np.bincount(d, minlength=len(pos_ids)) for d in draws_p]
        )
    u = _pair_counts(scores.neg, ne, len(neg_ids), scores.pos, pe, len(pos_ids))
    n_ne = np.bincount(ne, minlength=len(neg_ids)).astype(float)
    n_pe = np.bincount(pe, minlength=len(pos_ids)).astype(float)
    auc = np.einsum("bi,ij,bj->b", wn, u, wp) / ((wn @ n_ne) * (wp @ n_pe))
    values = {"auroc": auc, **_rates(scores, wn, wp, ne, pe)}
    return NetworkMetrics(
        point={k: float(v[0]) for k, v in values.items()},
        replicates={k: v[1:] for k, v in values.items()},
        n_neg=int(scores.neg.size),
        n_pos=int(scores.pos.size),
    )


def across_networks(nets: list[NetworkMetrics], seed: int = 0) -> dict[str, float]:
    """Mean over networks of each metric with a two-stage bootstrap 95 % interval
    (``<m>_lo``, ``<m>_hi``) and, for two or more networks, the Student-t interval
    across networks (``<m>_t_lo``, ``<m>_t_hi``)."""
    rng = np.random.default_rng(seed)
    out: dict[str, float] = {"n_networks": len(nets)}
    for m in METRICS:
        points = np.array([n.point[m] for n in nets])
        reps = np.stack([n.replicates[m] for n in nets])  # (n_networks, B)
        n, b = reps.shape
        pick_net = rng.integers(n, size=(b, n))
        pick_rep = rng.integers(b, size=(b, n))
        two_stage = reps[pick_net, pick_rep].mean(axis=1)
        out[m] = float(points.mean())
        out[f"{m}_lo"], out[f"{m}_hi"] = (float(v) for v in np.quantile(two_stage, [0.025, 0.975]))
        _, lo, hi = mean_ci(points) if n >= 2 else (math.nan, math.nan, math.nan)
        out[f"{m}_t_lo"], out[f"{m}_t_hi"] = lo, hi
    return out
