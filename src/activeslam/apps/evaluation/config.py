"""The evaluation sweep's configuration, level labels and epoch seeds."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from activeslam.apps.evaluation.protocol import PROTOCOLS
from activeslam.errors import ConfigError
from activeslam.policy import ACTING_MODES, OVERRIDE_THRESHOLD, SIGMA_MODES
from activeslam.robustness.perturbations import DEFAULT_LEVELS, NOISES, SIGMA_NOISES
from activeslam.seeding import derive_seed, label_key

__all__ = ["EVAL_MODES", "EvalConfig", "eval_seed", "level_label"]

EVAL_MODES = ACTING_MODES
"""Acting modes of an evaluation (:data:`activeslam.policy.ACTING_MODES`)."""


@dataclass(frozen=True)
class EvalConfig:
    """An evaluation sweep of one agent under one kind of perturbation."""

    noise: str = "gaussian"
    """``none``, ``gaussian``, ``fgsm``, ``pgd`` or ``stealth`` (PGD that keeps the variance low)."""
    levels: tuple[float, ...] | None = None
    """sigma / eps values [m]; None: the thesis's list for ``noise`` (DEFAULT_LEVELS)."""
    epochs: int = 200
    """Epoch samples per level (thesis: 200)."""
    epoch_steps: int = 1500
    """Steps per robot-epoch (thesis: 1500)."""
    robots: int = 16
    """Robot-epochs run in parallel in one vector env."""
    seed: int = 0
    """Seed of env resets, noise and baselines' randomness."""
    mode: str = "greedy"
    """``greedy`` (argmax mu, the default), ``override`` (the thesis's uncertainty-aware
    override), ``thompson`` (argmax of logits drawn from their Gaussian), ``risk-averse``
    (argmax mu - k sigma) or ``sample`` (draw from mu); see :mod:`activeslam.agents.policy`."""
    risk: float = 1.0
    """``risk-averse`` mode's k."""
    threshold: float | None = OVERRIDE_THRESHOLD
    """Override threshold tau (thesis code 0.3); None: the monitor's clean-calibrated threshold."""
    clip_min: float | None = None
    """None: perturbed depth is not clipped (thesis code); 0.0: clipped at 0 m."""
    include_clean: bool = True
    """Also run the clean level (needed by the monitor and as the reference)."""
    monitor_percentile: float = 99.0
    """Clean-frame variance percentile of the warning threshold (99: 1% false alarms)."""
    pgd_steps: int = 10
    """PGD / stealth steps."""
    pgd_step_size: float | None = None
    """PGD step alpha [m]; None: 2.5 eps / steps."""
    stealth_penalty: float = 10.0
    """Weight of the log-variance excess in the stealth attack."""
    world: str | None = None
    """World; None: the checkpoint's training world (circuit2 for baselines)."""
    env: dict = field(default_factory=dict)
    """Extra env keyword arguments (``activeslam.envs.EnvConfig``)."""
    threads: int = 1
    """torch threads per process (also in workers, so serial == parallel)."""
    variance: bool = True
    """False: the actor runs its mean path alone (no covariance, no warning signals; the
    records' variances are 0). Greedy and sampled actions are then the same, bit for bit
    (the VDP mean path never reads a variance), at a fraction of a Bayes actor's cost; the
    modes and the attack that read Sigma (override, thompson, risk-averse, stealth) need it."""
    protocol: str = "v2"
    """``v2`` (epochs from seeded random reachable poses, noisy actuation, respawn after a
    crash) or ``thesis`` (every epoch from spawn 0, Tables 4.1/4.2); see
    :mod:`activeslam.apps.evaluation.protocol`."""
    spawn_clearance: float = 0.4
    """Protocol v2: smallest obstacle distance of a start pose [m]."""
    actuation_noise: float = 0.05
    """Protocol v2: relative std of each wheel's speed (``RobotConfig.actuation_noise``)."""

    def __post_init__(self) -> None:
        if self.noise not in NOISES:
            raise ConfigError(f"noise {self.noise!r}: expected one of {list(NOISES)}")
        if self.mode not in EVAL_MODES:
            raise ConfigError(f"mode {self.mode!r}: expected one of {list(EVAL_MODES)}")
        if not (math.isfinite(self.risk) and self.risk >= 0):
            raise ConfigError(f"risk {self.risk!r}: expected a finite number >= 0")
        if self.epochs < 1 or self.epoch_steps < 1 or self.robots < 1:
            raise ConfigError("epochs, epoch_steps and robots must be >= 1")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(f"protocol {self.protocol!r}: expected one of {list(PROTOCOLS)}")
        if not self.variance and (self.mode in SIGMA_MODES or self.noise in SIGMA_NOISES):
            what = f"mode {self.mode!r}" if self.mode in SIGMA_MODES else f"noise {self.noise!r}"
            raise ConfigError(f"variance: {what} reads the covariance, so it needs variance: true")

    @property
    def level_list(self) -> tuple[float, ...]:
        levels = DEFAULT_LEVELS[self.noise] if self.levels is None else tuple(self.levels)
        for v in levels:
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"noise levels must be finite and >= 0, got {v}")
        return tuple(float(v) for v in levels)


def level_label(noise: str, level: float) -> str:
    """``clean`` or ``gaussian:0.1``-style label of a level."""
    return "clean" if noise == "none" else f"{noise}:{level:g}"


def eval_seed(seed: int, noise: str, level: float, epoch: int) -> int:
    """Env reset seed of robot-epoch ``epoch`` at a level (depends on nothing else)."""
    return derive_seed(seed, label_key(level_label(noise, level)), epoch)
