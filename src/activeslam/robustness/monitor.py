"""The warning signal: flag frames whose action variance is unusually high.

:class:`UncertaintyMonitor` calibrates a threshold on the action variance
``Sigma[a_hat, a_hat]`` of *clean* frames (a high percentile, 99 by default, i.e. a
1% false-alarm rate on clean data by construction) and then flags frames online.
:meth:`UncertaintyMonitor.assess` reports, for clean (held-out) vs perturbed
frames: the AUROC of the variance as a detector (threshold-free), the detection
rate at the calibrated threshold, and the false-alarm rate measured on the
held-out clean frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError
from activeslam.robustness.statistics import auroc

__all__ = ["UncertaintyMonitor"]


@dataclass
class UncertaintyMonitor:
    """Variance-threshold detector of perturbed frames.

    Args:
        percentile: the clean-frame percentile used as the threshold (99: 1% false alarms).
    """

    percentile: float = 99.0
    threshold: float = math.nan
    """The calibrated threshold (nan before :meth:`fit`)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.percentile < 100.0:
            raise ConfigError(f"monitor percentile must lie in (0, 100), got {self.percentile}")

    def fit(self, clean_variances) -> UncertaintyMonitor:
        """Set the threshold to the ``percentile`` of clean-frame variances."""
        v = np.asarray(clean_variances, dtype=np.float64).ravel()
        v = v[np.isfinite(v)]
        if v.size == 0:
            raise ConfigError("UncertaintyMonitor.fit: no clean variances to calibrate on")
        self.threshold = float(np.percentile(v, self.percentile))
        return self

    @property
    def fitted(self) -> bool:
        return math.isfinite(self.threshold)

    def flag(self, variances) -> np.ndarray:
        """True where the variance exceeds the threshold (online, per frame)."""
        if not self.fitted:
            raise ConfigError("UncertaintyMonitor.flag before fit()")
        return np.asarray(variances, dtype=np.float64) > self.threshold

    def assess(self, clean_heldout, perturbed) -> dict[str, float]:
        """AUROC (clean vs perturbed), detection rate and held-out false-alarm rate."""
        clean = np.asarray(clean_heldout, dtype=np.float64).ravel()
        pert = np.asarray(perturbed, dtype=np.float64).ravel()
        return {
            "auroc": auroc(clean, pert),
            "detection_rate": float(self.flag(pert).mean()) if pert.size else math.nan,
            "false_alarm_rate": float(self.flag(clean).mean()) if clean.size else math.nan,
            "threshold": self.threshold,
            "n_clean": int(clean.size),
            "n_perturbed": int(pert.size),
        }
