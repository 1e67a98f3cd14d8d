"""Uncertainty signals of a set of predictive samples (MC dropout, deep ensembles).

For T samples p_t (B, A) of the action probabilities of B frames, with the predictive
mean p = mean_t p_t and H[q] = -sum_a q_a log q_a (natural log):

- ``predictive_entropy`` H[p] (also ``entropy``, ActorPolicy's name for H(mu));
- ``expected_entropy`` mean_t H[p_t] (aleatoric part);
- ``mutual_information`` H[p] - mean_t H[p_t] >= 0: BALD (Houlsby et al. 2011), the
  disagreement of the samples (epistemic part; Gal & Ghahramani 2016 for MC dropout,
  Lakshminarayanan et al. 2017 for ensembles);
- ``variance`` Var_t p_t[a_hat] at a_hat = argmax p; ``trace`` sum_a Var_t p_t[a].

Variances are the samples' population variances (1/T), as the moments of the T-point
distribution. Everything is computed in float64.
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.special import xlogy

from activeslam.errors import ConfigError
from activeslam.policy import ActionChoice

__all__ = ["SAMPLE_MODES", "SAMPLE_SIGNALS", "sample_choice", "sample_signals"]

SAMPLE_SIGNALS = (
    "predictive_entropy",
    "expected_entropy",
    "mutual_information",
    "variance",
    "trace",
    "entropy",
)
SAMPLE_MODES = ("greedy", "sample")


def _as_samples(probs) -> np.ndarray:
    if isinstance(probs, torch.Tensor):
        probs = probs.detach().cpu().double().numpy()
    p = np.asarray(probs, dtype=np.float64)
    if p.ndim != 3 or p.shape[0] < 1:
        raise ConfigError(f"sample_signals: expected (T, B, A) probabilities, got {p.shape}")
    return p


def _entropy(p: np.ndarray) -> np.ndarray:
    """H[p] over the last axis (0 log 0 = 0)."""
    return -xlogy(p, p).sum(-1)


def sample_signals(probs) -> dict[str, np.ndarray]:
    """The per-frame (B,) signals of the module docstring from (T, B, A) samples."""
    p = _as_samples(probs)
    mean = p.mean(0)
    var = p.var(0)
    a_hat = mean.argmax(-1)
    predictive = _entropy(mean)
    expected = _entropy(p).mean(0)
    return {
        "predictive_entropy": predictive,
        "expected_entropy": expected,
        "mutual_information": np.maximum(predictive - expected, 0.0),
        "variance": np.take_along_axis(var, a_hat[:, None], -1)[:, 0],
        "trace": var.sum(-1),
        "entropy": predictive.copy(),
    }


def sample_choice(probs, mode: str = "greedy", generator=None) -> ActionChoice:
    """The :class:`ActionChoice` of (T, B, A) samples: probs = their mean, variances = their
    per-action variances, signals = :func:`sample_signals`; actions ``greedy`` (argmax of
    the mean) or ``sample`` (a draw from the mean, from ``generator``)."""
    if mode not in SAMPLE_MODES:
        raise ConfigError(f"mode must be one of {list(SAMPLE_MODES)}, got {mode!r}")
    p = _as_samples(probs)
    mean = p.mean(0)
    if mode == "greedy":
        actions = mean.argmax(-1)
    else:
        w = torch.from_numpy(np.clip(mean, 0.0, None))
        draw = torch.multinomial(w / w.sum(-1, keepdim=True), 1, generator=generator)
        actions = draw[:, 0].numpy()
    return ActionChoice(
        actions=actions.astype(np.int64),
        probs=mean,
        variances=p.var(0),
        signals=sample_signals(p),
    )
