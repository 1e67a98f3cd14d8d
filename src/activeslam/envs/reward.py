"""The thesis's exploration reward (Pedraza 2023, eq 3.6), vectorised over robots.

.. math::

    r = \\begin{cases}
        r_\\text{collision} & \\text{collision} \\\\
        r_\\text{straight} + \\tanh(\\eta / U) & \\text{going straight} \\\\
        r_\\text{turn} + \\tanh(\\eta / U) & \\text{turning}
    \\end{cases}

with ``U`` the SLAM uncertainty: the D-optimality criterion of the current pose's
(x, y, theta) marginal covariance (thesis eq 2.1) by default, or the whole
graph's D-opt when ``SlamConfig.graph_criterion`` is set. Lower uncertainty gives
a larger bonus, at most 1. The thesis's public code uses the same shape with
``eta = 0.01`` and the entropy of gmapping's particle weights in place of D-opt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError

__all__ = ["RewardConfig", "reward_terms", "thesis_reward"]


@dataclass(frozen=True)
class RewardConfig:
    """Constants of the thesis reward, eq 3.6 (defaults: the thesis's values)."""

    collision: float = -100.0
    """Reward of a step that ends in a collision (replaces every other term)."""
    straight: float = 1.0
    """Base reward of a straight action (w = 0): thesis eq 3.6."""
    turning: float = -0.1
    """Base reward of a turning action (w != 0): thesis eq 3.6."""
    eta: float = 0.01
    """Scale of the uncertainty bonus tanh(eta / U) (thesis public code: 0.01)."""
    min_uncertainty: float = 1e-12
    """Floor on U before the division, so that U = 0 gives the full bonus tanh(inf) = 1."""

    def __post_init__(self) -> None:
        for name in ("collision", "straight", "turning", "eta", "min_uncertainty"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"reward.{name} must be finite, got {getattr(self, name)}")
        if self.eta < 0:
            raise ConfigError(f"reward.eta must be >= 0, got {self.eta}")
        if self.min_uncertainty <= 0:
            raise ConfigError(f"reward.min_uncertainty must be > 0, got {self.min_uncertainty}")


def reward_terms(
    collided: np.ndarray, turning: np.ndarray, uncertainty: np.ndarray, cfg: RewardConfig
) -> tuple[np.ndarray, np.ndarray]:
    """The two terms of eq 3.6 for each robot: ``(base, bonus)``, reward = base + bonus.

    Args:
        collided: (N,) bool, the step ended in a collision.
        turning: (N,) bool, the action turned (w != 0).
        uncertainty: (N,) the SLAM uncertainty U (D-opt); NaN counts as infinite
            (no bonus).
        cfg: the constants.

    Returns:
        ``base``: ``cfg.collision``, ``cfg.turning`` or ``cfg.straight``;
        ``bonus``: tanh(eta / max(U, min_uncertainty)), 0 on a collision.
    """
    collided = np.asarray(collided, dtype=bool)
    u = np.asarray(uncertainty, dtype=np.float64)
    u = np.where(np.isnan(u), np.inf, np.maximum(u, cfg.min_uncertainty))
    base = np.where(collided, cfg.collision, np.where(turning, cfg.turning, cfg.straight))
    bonus = np.where(collided, 0.0, np.tanh(cfg.eta / u))
    return base, bonus


def thesis_reward(
    collided: np.ndarray, turning: np.ndarray, uncertainty: np.ndarray, cfg: RewardConfig
) -> np.ndarray:
    """Thesis eq 3.6 for each robot (float64 array shaped like ``collided``)."""
    base, bonus = reward_terms(collided, turning, uncertainty, cfg)
    return base + bonus
