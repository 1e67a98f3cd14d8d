"""The result records (dataclasses). A field named ``return_`` is ``return`` in JSON."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

__all__ = [
    "SCHEMA_VERSION",
    "DOptStats",
    "EpochRecord",
    "EvaluationResult",
    "ExplorationResult",
    "LevelSummary",
    "LiveMonitor",
    "LiveMonitorLevel",
    "MonitorAssessment",
    "MonitorInfo",
    "Stat",
    "Timing",
]

SCHEMA_VERSION = 1
"""Version of every record's ``metrics.json`` form; bumped when a field changes."""

_RETURN = {"json": "return"}
_OMIT_NONE = {"omit_none": True}
"""An optional field left out of JSON (and not required by the schema) when it is None:
files of runs that do not use it stay as they were."""


@dataclass(frozen=True)
class Stat:
    """Summary of samples: the thesis's Max and Avg, and 95% intervals of the mean."""

    n: int
    max: float
    mean: float
    median: float
    std: float
    min: float
    ci95: tuple[float, float]
    """Student-t interval of the mean."""
    ci95_boot: tuple[float, float]
    """Seeded percentile-bootstrap interval of the mean."""


@dataclass(frozen=True)
class EpochRecord:
    """One robot-epoch of an evaluation level."""

    label: str
    noise: str
    level: float
    epoch: int
    env_seed: int
    return_: float = field(metadata=_RETURN)
    collisions: int
    coverage: float
    """Max over the epoch of the SLAM map's coverage of the world's free space."""
    variance: float
    """Mean Sigma[a_hat, a_hat] over the epoch's frames (0 for a deterministic policy)."""
    snr_db: float | None
    """Mean SNR of the perturbation seen [dB]; None when every frame was clean."""
    overrides: int
    frames: int
    spawn: tuple[float, float, float] | None = None
    """The epoch's start pose (x, y, yaw)."""


@dataclass(frozen=True)
class Timing:
    seconds: float
    env_steps: int
    steps_per_s: float


@dataclass(frozen=True)
class MonitorAssessment:
    """The variance monitor on held-out clean frames vs a level's frames."""

    auroc: float
    detection_rate: float
    false_alarm_rate: float
    threshold: float
    n_clean: int
    n_perturbed: int


@dataclass(frozen=True)
class MonitorInfo:
    """How the variance monitor was calibrated."""

    percentile: float
    threshold: float
    calibrated_on: str
    held_out: str


@dataclass(frozen=True)
class LiveMonitorLevel:
    """The live monitor (``evaluate --monitor``) on one evaluated level."""

    label: str
    flag_rate: float
    """Fraction of the level's frames flagged: the live false-alarm rate on the clean
    level, the detection rate on a perturbed one (nan without frames)."""
    frames: int


@dataclass(frozen=True)
class LiveMonitor:
    """``evaluate --monitor SIGNAL``: a threshold on one per-frame signal, calibrated on
    clean epochs of their own seed stream, and its flag rate on every evaluated level."""

    signal: str
    false_alarm: float
    """The target false-alarm rate (threshold = the clean frames' 1 - false_alarm quantile)."""
    threshold: float
    calibration_seed: int
    """The evaluation seed of the calibration epochs (``derive_seed(seed, MONITOR_SALT)``)."""
    calibration_epochs: int
    calibration_frames: int
    levels: list[LiveMonitorLevel]


@dataclass(frozen=True)
class LevelSummary:
    """One perturbation level of an evaluation: statistics over its robot-epochs."""

    label: str
    noise: str
    level: float
    mode: str
    threshold: float | None
    return_: Stat = field(metadata=_RETURN)
    collisions: Stat
    coverage: Stat
    variance: float | None
    """Mean Sigma[a_hat, a_hat] over every frame of the level."""
    variance_epochs: Stat
    snr_db: float | None
    override_rate: float
    frames: int
    timing: Timing
    signal_auroc: dict[str, float] = field(default_factory=dict)
    """AUROC of each warning signal, held-out clean frames vs this level's."""
    monitor: MonitorAssessment | None = None


@dataclass(frozen=True)
class EvaluationResult:
    """One ``activeslam evaluate`` run: an agent under one kind of perturbation."""

    KIND: ClassVar[str] = "activeslam-evaluate"

    agent: str
    """``bayes``, ``det`` or a baseline name."""
    agent_kind: str
    """``bayes``, ``det`` or ``baseline``."""
    checkpoint: str | None
    world: str
    noise: str
    seed: int
    protocol: str
    """``thesis`` or ``v2`` (:mod:`activeslam.apps.evaluation.protocol`)."""
    config: dict[str, Any]
    """The :class:`~activeslam.apps.evaluation.EvalConfig`, as a mapping."""
    override_threshold: float | None
    snr_definition: str
    monitor: MonitorInfo | None
    levels: list[LevelSummary]
    wall_seconds: float
    live_monitor: LiveMonitor | None = field(default=None, metadata=_OMIT_NONE)
    """``evaluate --monitor``'s block; absent from ``metrics.json`` without the option."""
    kind: str = KIND
    schema_version: int = SCHEMA_VERSION

    def level(self, label: str) -> LevelSummary | None:
        """The level called ``label`` (``clean``, ``gaussian:0.1``, ...), if evaluated."""
        return next((s for s in self.levels if s.label == label), None)

    @property
    def mode(self) -> str:
        return str(self.config.get("mode", "greedy"))

    @property
    def epochs(self) -> int:
        return int(self.config.get("epochs", 0))

    @property
    def epoch_steps(self) -> int:
        return int(self.config.get("epoch_steps", 0))


@dataclass(frozen=True)
class DOptStats:
    """The SLAM uncertainty criterion over an exploration run."""

    criterion: str
    initial: float
    final: float
    mean: float
    max: float
    min: float


@dataclass(frozen=True)
class ExplorationResult:
    """One ``activeslam explore`` run: a policy exploring a world with SLAM."""

    KIND: ClassVar[str] = "activeslam-explore"

    agent: str
    world: str
    seed: int
    steps: int
    steps_requested: int
    exploration_complete: bool
    coverage: float
    coverage_curve: list[tuple[int, float]]
    """(step, coverage) every 50 steps and at the end."""
    map_accuracy: float
    map_known_cells: int
    ate_slam: float
    ate_odom: float
    ate_odom_all_steps: float
    rpe_slam: float
    rpe_odom: float
    ate_alignment: str
    distance: float
    keyframes: int
    loop_closures: int
    collisions: int
    d_opt: DOptStats
    wall_time_s: float
    slam_ms_per_step: float
    slam_keyframe_ms: float
    slam_loop_attempt_ms: float
    files: dict[str, str]
    kind: str = KIND
    schema_version: int = SCHEMA_VERSION
