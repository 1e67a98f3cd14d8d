"""``evaluate --monitor SIGNAL``: the warning signal as it would run live.

The :class:`~activeslam.robustness.UncertaintyMonitor` on one per-frame signal gets its
threshold from clean *calibration epochs*: the clean level under the same protocol, mode
and threshold, but with the evaluation seed ``derive_seed(seed, MONITOR_SALT)``, so other
start poses and env seeds than every evaluated epoch (none of the evaluation's clean
epochs is used). The threshold is the calibration frames' ``1 - false_alarm`` quantile.
Then on every evaluated level the monitor flags each frame: the flag rate is the live
false-alarm rate on the clean level and the detection rate on a perturbed one
(:class:`~activeslam.results.records.LiveMonitor` in ``metrics.json``).

The frames are the level's recorded signals (``LevelRun.frame_variance`` and
``frame_signals``). The option enters no level's cache key: the calibration epochs are a
level of their own (``monitor_clean``), keyed by their seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from activeslam.agents.policy import SIGNALS
from activeslam.apps.evaluation.config import EvalConfig
from activeslam.apps.evaluation.level import LevelRun
from activeslam.errors import ConfigError
from activeslam.results.records import LiveMonitor, LiveMonitorLevel
from activeslam.robustness import UncertaintyMonitor
from activeslam.seeding import MONITOR_SALT, derive_seed

__all__ = [
    "MONITOR_SIGNALS",
    "MonitorOption",
    "calibration_config",
    "check_agent_signal",
    "live_monitor",
    "signal_values",
]

MONITOR_SIGNALS = SIGNALS
"""The per-frame signals an evaluation records (every :data:`ActorPolicy
<activeslam.agents.policy.SIGNALS>` signal)."""
_BAYES_ONLY = ("trace", "logit_variance", "logit_trace")
"""Signals of the Bayesian actor's covariance: a deterministic actor records none."""


@dataclass(frozen=True)
class MonitorOption:
    """``--monitor SIGNAL --monitor-false-alarm RATE``."""

    signal: str
    false_alarm: float = 0.01

    def __post_init__(self) -> None:
        if self.signal not in MONITOR_SIGNALS:
            raise ConfigError(f"--monitor {self.signal!r}: expected one of {list(MONITOR_SIGNALS)}")
        if not 0.0 < self.false_alarm < 1.0:
            raise ConfigError(
                f"--monitor-false-alarm {self.false_alarm}: expected a rate in (0, 1)"
            )


def calibration_config(cfg: EvalConfig) -> EvalConfig:
    """The calibration epochs' config: ``cfg`` with the seed of their own stream."""
    return replace(cfg, seed=derive_seed(cfg.seed, MONITOR_SALT))


def check_agent_signal(checkpoint, option: MonitorOption) -> None:
    """Refuse, before anything runs, a signal the agent does not record."""
    from activeslam.agents.checkpoint import read_meta

    if isinstance(checkpoint, torch.nn.Module):
        kind = getattr(checkpoint, "kind", None)
    else:
        kind = read_meta(checkpoint).get("config", {}).get("agent")
    if kind == "det" and option.signal in _BAYES_ONLY:
        raise ConfigError(f"--monitor {option.signal}: the det agent records no such signal "
                          f"(it records variance = 0 and entropy)")  # fmt: skip


def signal_values(run: LevelRun, signal: str) -> np.ndarray:
    """The level's per-frame values of ``signal`` (float64)."""
    if signal == "variance":
        return np.asarray(run.frame_variance, dtype=np.float64)
    if signal not in run.frame_signals:
        raise ConfigError(f"--monitor {signal}: level {run.label} recorded no such signal; "
                          f"recorded: {['variance', *sorted(run.frame_signals)]}")  # fmt: skip
    return np.asarray(run.frame_signals[signal], dtype=np.float64)


def live_monitor(option: MonitorOption, cfg: EvalConfig, calib: LevelRun,
                 runs: list[LevelRun]) -> LiveMonitor:  # fmt: skip
    """Fit on the calibration epochs' frames, then flag every evaluated level's frames."""
    monitor = UncertaintyMonitor(signal=option.signal, false_alarm=option.false_alarm)
    clean = signal_values(calib, option.signal)
    monitor.fit(clean)
    levels = []
    for run in runs:
        values = signal_values(run, option.signal)
        levels.append(LiveMonitorLevel(run.label, monitor.flag_rate(values), int(values.size)))
    return LiveMonitor(
        signal=option.signal,
        false_alarm=option.false_alarm,
        threshold=monitor.threshold,
        calibration_seed=calibration_config(cfg).seed,
        calibration_epochs=len(calib.records),
        calibration_frames=int(np.isfinite(clean).sum()),
        levels=levels,
    )
