"""The policy protocol: observations (+ optional context) in, a typed :class:`ActionChoice` out."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = [
    "ACTING_MODES",
    "OVERRIDE_THRESHOLD",
    "SIGMA_MODES",
    "ActionChoice",
    "Policy",
    "PolicyContext",
    "fixed_choice",
]

OVERRIDE_THRESHOLD = 0.3
"""The thesis code's override threshold tau on Sigma[a_hat, a_hat] (docs/design.md,
"Thesis text versus code"): the one default of every override mode."""
ACTING_MODES = ("greedy", "override", "thompson", "risk-averse", "sample")
"""How a learned actor turns its action distribution into an action (docs/agents.md,
"Acting modes")."""
SIGMA_MODES = ("override", "thompson", "risk-averse")
"""The acting modes that read the covariance Sigma (the rest need only the mean)."""


@dataclass(frozen=True)
class ActionChoice:
    """Actions for a batch of B frames and the distribution they came from."""

    actions: np.ndarray
    """(B,) int64 chosen actions."""
    probs: np.ndarray
    """(B, A) action probabilities (the mean mu for a Bayesian actor)."""
    variances: np.ndarray | None = None
    """(B, A) diagonal of the covariance Sigma of the probabilities; None without one."""
    overridden: np.ndarray | None = None
    """(B,) bool: an uncertainty-aware rule changed the action; None: never."""
    signals: Mapping[str, np.ndarray] = field(default_factory=dict)
    """Named per-frame signals (B,) float64, e.g. ``variance`` = Sigma[a_hat, a_hat] at
    a_hat = argmax mu (the thesis's), ``trace`` = tr Sigma, ``entropy`` = H(mu)."""

    @property
    def variance(self) -> np.ndarray:
        """(B,) Sigma[a, a] of the chosen actions (0 without a covariance)."""
        if self.variances is None:
            return np.zeros(self.actions.shape)
        return np.take_along_axis(self.variances, self.actions[:, None], -1)[:, 0]


@dataclass(frozen=True)
class PolicyContext:
    """Read-only per-step context of N robots, for policies that plan on the SLAM output."""

    pose_estimate: np.ndarray
    """(N, 3) SLAM pose estimate (x, y, yaw)."""
    occupancy_map: Callable[[int], Any]
    """``occupancy_map(i)``: robot i's current SLAM map (an :class:`OccupancyMap`);
    built on demand, since it costs a pass over the grid."""
    new_episode: np.ndarray
    """(N,) bool: robot i's episode restarts at this step (its SLAM is new; the action
    is ignored by a next-step autoreset): per-robot plans must be dropped."""
    relocated: np.ndarray
    """(N,) bool: robot i was put back at a spawn after a collision, in the same episode
    and map (``EnvConfig.on_collision = "respawn"``): plans made before are stale."""


@runtime_checkable
class Policy(Protocol):
    """Anything that picks actions for a batch of robots."""

    name: str
    """A short name for tables and logs (``bayes``, ``det``, ``frontier``, ...)."""

    def reset(self, seeds: Sequence[int]) -> None:
        """Start a round of robot-epochs, robot i from env seed ``seeds[i]`` (per-robot
        randomness of the policy derives from it)."""
        ...

    def act(self, obs: np.ndarray, context: PolicyContext | None = None) -> ActionChoice:
        """Actions for a batch of observations (B, ...) of the env's observation space."""
        ...


def fixed_choice(actions: np.ndarray, n_actions: int = 3) -> ActionChoice:
    """The choice of a policy that picks ``actions`` with certainty (one-hot probabilities)."""
    actions = np.asarray(actions, dtype=np.int64)
    probs = np.zeros((actions.size, n_actions))
    probs[np.arange(actions.size), actions] = 1.0
    return ActionChoice(actions=actions, probs=probs)
