"""The warning signal: flag frames whose uncertainty signal is unusually high (or low).

:class:`UncertaintyMonitor` calibrates a threshold on one per-frame signal of *clean*
frames, by default the action variance ``Sigma[a_hat, a_hat]`` (``signal="variance"``),
or any other named signal of :attr:`ActionChoice.signals
<activeslam.policy.ActionChoice.signals>` (``entropy``, ``trace``, BALD
``mutual_information`` of MC dropout or an ensemble, Houlsby et al. 2011, ...). The
threshold is a high percentile of the clean values: 99 by default, i.e. a target
false-alarm rate of 1% on clean data (``false_alarm=0.01``, the same thing). It then
flags frames online. :meth:`UncertaintyMonitor.assess` reports, for clean (held-out) vs
perturbed frames: the AUROC of the signal as a detector (threshold-free), the detection
rate at the calibrated threshold, and the false-alarm rate measured on the held-out
clean frames.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError
from activeslam.robustness.statistics import auroc

__all__ = ["UncertaintyMonitor"]


@dataclass
class UncertaintyMonitor:
    """Threshold detector of perturbed frames on one per-frame signal.

    Args:
        percentile: the clean-frame percentile used as the threshold (99: 1% false alarms).
        threshold: a fixed threshold (nan: calibrate with :meth:`fit`).
        signal: the name of the signal thresholded, where values come as a mapping of
            named signals (:attr:`ActionChoice.signals`).
        false_alarm: the target false-alarm rate; when given it sets ``percentile`` to
            ``100 (1 - false_alarm)``.
        tail: ``high`` (alarm when the signal exceeds the threshold, the thesis's
            direction) or ``low`` (alarm when it falls below the clean frames' low
            quantile: blur, for one, lowers sigma_hat).
    """

    percentile: float = 99.0
    threshold: float = math.nan
    """The calibrated threshold (nan before :meth:`fit`)."""
    signal: str = "variance"
    false_alarm: float | None = None
    tail: str = "high"

    def __post_init__(self) -> None:
        if self.tail not in ("high", "low"):
            raise ConfigError(f"monitor tail must be high or low, got {self.tail!r}")
        if self.false_alarm is not None:
            if not 0.0 < self.false_alarm < 1.0:
                raise ConfigError(f"monitor false alarm must lie in (0, 1), got {self.false_alarm}")
            self.percentile = 100.0 * (1.0 - float(self.false_alarm))
        if not 0.0 < self.percentile < 100.0:
            raise ConfigError(f"monitor percentile must lie in (0, 100), got {self.percentile}")
        if not isinstance(self.signal, str) or not self.signal:
            raise ConfigError(f"monitor signal must be a signal name, got {self.signal!r}")

    @property
    def target_false_alarm(self) -> float:
        """The false-alarm rate the threshold aims at on clean frames, 1 - percentile / 100."""
        return 1.0 - self.percentile / 100.0

    def values(self, values) -> np.ndarray:
        """float64 values of the monitored signal: ``values`` itself, or its entry
        ``signal`` when it is a mapping of named signals (e.g. ``ActionChoice.signals``)."""
        if isinstance(values, Mapping):
            if self.signal not in values:
                raise ConfigError(f"monitor signal {self.signal!r} not recorded; "
                                  f"available: {sorted(values)}")  # fmt: skip
            values = values[self.signal]
        return np.asarray(values, dtype=np.float64)

    def fit(self, clean_values) -> UncertaintyMonitor:
        """Set the threshold to the ``percentile`` of the clean frames' values (the
        ``100 - percentile`` one for the low tail)."""
        v = self.values(clean_values).ravel()
        v = v[np.isfinite(v)]
        if v.size == 0:
            raise ConfigError(f"UncertaintyMonitor.fit: no clean {self.signal} to calibrate on")
        q = self.percentile if self.tail == "high" else 100.0 - self.percentile
        self.threshold = float(np.percentile(v, q))
        return self

    @property
    def fitted(self) -> bool:
        return math.isfinite(self.threshold)

    def flag(self, values) -> np.ndarray:
        """True where the signal is beyond the threshold on the monitored tail (online, per frame)."""
        if not self.fitted:
            raise ConfigError("UncertaintyMonitor.flag before fit()")
        v = self.values(values)
        return v > self.threshold if self.tail == "high" else v < self.threshold

    def flag_rate(self, values) -> float:
        """The fraction of frames flagged (nan without frames): the false-alarm rate on
        clean frames, the detection rate on perturbed ones."""
        flags = self.flag(values).ravel()
        return float(flags.mean()) if flags.size else math.nan

    def assess(self, clean_heldout, perturbed) -> dict[str, float]:
        """AUROC (clean vs perturbed), detection rate and held-out false-alarm rate."""
        sign = 1.0 if self.tail == "high" else -1.0
        clean = self.values(clean_heldout).ravel()
        pert = self.values(perturbed).ravel()
        return {
            "auroc": auroc(sign * clean, sign * pert),
            "detection_rate": self.flag_rate(pert),
            "false_alarm_rate": self.flag_rate(clean),
            "threshold": self.threshold,
            "n_clean": int(clean.size),
            "n_perturbed": int(pert.size),
        }
