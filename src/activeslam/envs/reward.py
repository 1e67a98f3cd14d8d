"""Reward presets of the ActiveSLAM environments, selected by name, vectorised over robots.

``RewardConfig.preset`` (env keyword ``reward="thesis"`` / ``reward="exploration"``, or
``reward={"preset": ..., <constants>}``) picks one of :data:`REWARD_PRESETS`. Each preset
computes named per-robot *terms* from a :class:`RewardInputs`; the step's reward is their
sum, and the env's info shows each term as ``info["reward_<term>"]`` (see
:func:`reward_info_keys`).

``thesis`` (default): Pedraza 2023, eq 3.6,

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
Terms: ``base`` (-100, 1 or -0.1) and ``uncertainty`` (the tanh term, 0 on a collision).

``exploration``: every term moves with the map or the pose uncertainty (see
:func:`exploration_terms` for the formulas, sources and measured ranges). Terms:
``cells`` (newly known map area), ``uncertainty`` (decrease of log D-opt), ``collision``
and ``loop_closure``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError

__all__ = [
    "REWARD_PRESETS",
    "RewardConfig",
    "RewardInputs",
    "RewardPreset",
    "compute_reward",
    "exploration_terms",
    "reward_info_keys",
    "reward_terms",
    "thesis_reward",
    "thesis_terms",
]


@dataclass(frozen=True)
class RewardConfig:
    """The reward preset and its constants (defaults: the thesis's eq 3.6 values).

    ``collision``, ``straight``, ``turning``, ``eta``, ``min_uncertainty`` belong to the
    ``thesis`` preset; ``new_area_scale``, ``d_opt_scale``, ``d_opt_floor``,
    ``crash_penalty``, ``loop_bonus`` to the ``exploration`` preset. A preset ignores the
    other's constants.
    """

    preset: str = "thesis"
    """Which reward: ``thesis`` (eq 3.6) or ``exploration`` (map gain, D-opt change,
    collision, loop closure); see :data:`REWARD_PRESETS`."""
    collision: float = -100.0
    """thesis: reward of a step that ends in a collision (replaces every other term)."""
    straight: float = 1.0
    """thesis: base reward of a straight action (w = 0): thesis eq 3.6."""
    turning: float = -0.1
    """thesis: base reward of a turning action (w != 0): thesis eq 3.6."""
    eta: float = 0.01
    """thesis: scale of the uncertainty bonus tanh(eta / U) (thesis public code: 0.01)."""
    min_uncertainty: float = 1e-12
    """thesis: floor on U before the division, so that U = 0 gives the full bonus
    tanh(inf) = 1."""
    new_area_scale: float = 1.0
    """exploration: newly known map area [m^2] worth a ``cells`` term of 1 (clipped to
    [-1, 1]). 1 m^2 = 400 cells at 0.05 m, about the 95th percentile of a keyframe's gain
    on circuit2 (benchmarks/reward_ranges.py)."""
    d_opt_scale: float = 1.0
    """exploration: decrease of log(U) worth an ``uncertainty`` term of 1 (clipped to
    [-1, 1])."""
    d_opt_floor: float = 1e-4
    """exploration: U is floored here before the log (in U's units; the default suits
    the pose-covariance D-opt, i.e. about 1 cm / 0.01 rad): changes below it, such as the
    growth from the 1e-6 start prior in an episode's first steps, count as none."""
    crash_penalty: float = -5.0
    """exploration: the ``collision`` term of a step that ends in a collision (every other
    term is 0 then): a crash costs as much as 5 m^2 of new map."""
    loop_bonus: float = 0.0
    """exploration: the ``loop_closure`` term of a step in which SLAM closed a loop (0, the
    default, disables it: unlike the other terms it is not bounded over an episode, and a
    policy trained with 0.5 learned to circle in a corner, closing 27-38 loops per 1500
    steps)."""

    def __post_init__(self) -> None:
        if not isinstance(self.preset, str) or self.preset not in REWARD_PRESETS:
            raise ConfigError(
                f"reward.preset: unknown reward preset {self.preset!r}; "
                f"valid: {sorted(REWARD_PRESETS)}"
            )
        for name in (
            "collision", "straight", "turning", "eta", "min_uncertainty",
            "new_area_scale", "d_opt_scale", "d_opt_floor", "crash_penalty", "loop_bonus",
        ):  # fmt: skip
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"reward.{name} must be finite, got {getattr(self, name)}")
        if self.eta < 0:
            raise ConfigError(f"reward.eta must be >= 0, got {self.eta}")
        for name in ("min_uncertainty", "new_area_scale", "d_opt_scale", "d_opt_floor"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"reward.{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class RewardInputs:
    """What a preset may read for one step of N robots ((N,) arrays)."""

    collided: np.ndarray
    """bool: the step ended in a collision."""
    turning: np.ndarray
    """bool: the action turned (w != 0)."""
    uncertainty: np.ndarray
    """U after the step (``info["d_opt"]``); NaN: unknown."""
    uncertainty_prev: np.ndarray | None = None
    """U before the step (the previous step's ``info["d_opt"]``, or the reset's)."""
    new_area: np.ndarray | None = None
    """Map area [m^2] that became known (free or occupied) this step: the change of the
    SLAM map's known-cell count times the cell area (negative when a loop closure's map
    rebuild forgets cells)."""
    loop_closure: np.ndarray | None = None
    """bool: SLAM closed a loop this step."""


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


def thesis_terms(inputs: RewardInputs, cfg: RewardConfig) -> dict[str, np.ndarray]:
    """The ``thesis`` preset: ``{"base": ..., "uncertainty": ...}`` of :func:`reward_terms`.

    Measured on circuit2 (benchmarks/reward_ranges.py, percentiles 1 / 5 / 50 / 95 / 99
    over 4 robots x 1500 steps): ``base`` is -100 on a collision, else 1 or -0.1;
    ``uncertainty`` (tanh(0.01 / U)) frontier 0.41 / 0.43 / 0.85 / 1.00 / 1.00, random
    0.88 / 0.99 / 1.00 / 1.00 / 1.00 (U stays below 0.025: the bonus is never small).
    """
    base, bonus = reward_terms(inputs.collided, inputs.turning, inputs.uncertainty, cfg)
    return {"base": base, "uncertainty": bonus}


def exploration_terms(inputs: RewardInputs, cfg: RewardConfig) -> dict[str, np.ndarray]:
    """The ``exploration`` preset: four terms, each 0 except ``collision`` on a collision.

    - ``cells`` = clip(A / ``new_area_scale``, -1, 1), A the map area [m^2] that became
      known (free or occupied in the SLAM occupancy grid) this step: the information
      gain of a map update counted in cells, as frontier and information-gain explorers
      reward it (Yamauchi 1997, "A frontier-based approach for autonomous exploration";
      Stachniss, Grisetti & Burgard 2005, "Information gain-based exploration using
      Rao-Blackwellized particle filters"). Nonzero only at keyframes (the map changes
      there); negative when a loop closure's rebuild leaves fewer cells known.
    - ``uncertainty`` = clip((log max(U_prev, f) - log max(U, f)) / ``d_opt_scale``,
      -1, 1), f = ``d_opt_floor``: the decrease of log D-opt, i.e. of the mean log
      eigenvalue of the pose covariance, (2/3) of the decrease of its Gaussian entropy
      (Carrillo, Reid & Castellanos 2012, "On the comparison of uncertainty criteria for
      active SLAM"; Placed & Castellanos 2020, "A deep reinforcement learning approach
      for active SLAM" (D3QN), reward the D-opt criterion itself; with
      ``slam.graph_criterion`` U is the reciprocal graph D-opt of the reduced weighted
      Laplacian, and the term is the increase of log graph D-opt, Placed & Castellanos
      2022, "Enough is enough: towards autonomous uncertainty-driven stopping criteria").
      Unlike D-opt itself the change of its log does not depend on the units (m vs rad).
      Positive at keyframes (ICP and loop closures shrink the covariance), slightly
      negative between them (odometry grows it). 0 where U or U_prev is NaN.
    - ``collision`` = ``crash_penalty`` (-5) on a collision, else 0.
    - ``loop_closure`` = ``loop_bonus`` when SLAM closed a loop, else 0 (off by default).
      A loop closure shrinks the pose D-opt no more than an ordinary ICP keyframe does
      (measured -0.3..-0.4 in log on circuit2), so a bonus would mark it; but ``cells``
      and ``uncertainty`` telescope (their sum over an episode is bounded by the map's
      area and by log U's range), while a per-closure bonus does not: circling where the
      map is known pays it again and again (``RewardConfig.loop_bonus``).

    Scales: ``new_area_scale`` = 1 m^2 (400 cells at 0.05 m, about the 95th percentile
    of a keyframe's gain), ``d_opt_scale`` = 1, so that each term spans about [0, 1] or
    [-1, 1]. Measured on circuit2 (``python benchmarks/reward_ranges.py``: 4 robots x
    1500 steps, seed 0, valid steps only), percentiles 1 / 5 / 50 / 95 / 99, frontier
    policy (5999 steps) | uniform random actions (5966 steps):

    - ``cells``: -0.003 / 0 / 0 / 0.13 / 0.53 | 0 / 0 / 0 / 0.03 / 0.49; nonzero on
      9.4 % | 5.3 % of steps, clipped at 1 on 0.5 % | 0.1 %;
    - ``uncertainty``: -0.21 / -0.11 / -0.03 / 0.34 / 0.69 | -0.46 / -0.27 / -0.05 /
      0.37 / 1.00; min -0.50 | -0.78, clipped at 1 on 0.03 % | 4.0 %;
    - ``collision``: on 0.02 % | 0.57 % of steps;
    - ``loop_closure``: SLAM closes a loop on 0.05 % | 0 % of steps;
    - the reward (with the earlier crash penalty -1 and loop bonus 0.5; neither moves
      these percentiles, as both act on under 1 % of steps): -0.21 / -0.11 / -0.03 / 0.59 / 1.22 | -0.58 / -0.28 / -0.05 / 0.59 /
      1.47.
    """
    collided = np.asarray(inputs.collided, dtype=bool)
    n = collided.shape[0]
    zero = np.zeros(n)
    if inputs.new_area is None:
        cells = zero
    else:
        area = np.asarray(inputs.new_area, dtype=np.float64)
        cells = np.where(collided, 0.0, np.clip(area / cfg.new_area_scale, -1.0, 1.0))
    if inputs.uncertainty_prev is None:
        unc = zero
    else:
        f = cfg.d_opt_floor
        u = np.asarray(inputs.uncertainty, dtype=np.float64)
        u0 = np.asarray(inputs.uncertainty_prev, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            drop = (np.log(np.maximum(u0, f)) - np.log(np.maximum(u, f))) / cfg.d_opt_scale
        unc = np.where(collided | np.isnan(drop), 0.0, np.clip(drop, -1.0, 1.0))
    coll = np.where(collided, cfg.crash_penalty, 0.0)
    if inputs.loop_closure is None:
        loop = zero
    else:
        lc = np.asarray(inputs.loop_closure, dtype=bool)
        loop = np.where(lc & ~collided, cfg.loop_bonus, 0.0)
    return {"cells": cells, "uncertainty": unc, "collision": coll, "loop_closure": loop}


@dataclass(frozen=True)
class RewardPreset:
    """A named reward: its terms (summed in this order) and what it needs from the env."""

    name: str
    terms: tuple[str, ...]
    """Term names; the env's info has ``reward_<term>`` for each."""
    compute: Callable[[RewardInputs, RewardConfig], dict[str, np.ndarray]]
    needs_map: bool = False
    """The env must count the SLAM map's known cells (``RewardInputs.new_area``)."""


REWARD_PRESETS: dict[str, RewardPreset] = {
    "thesis": RewardPreset("thesis", ("base", "uncertainty"), thesis_terms),
    "exploration": RewardPreset(
        "exploration",
        ("cells", "uncertainty", "collision", "loop_closure"),
        exploration_terms,
        needs_map=True,
    ),  # fmt: skip
}
"""The reward presets by name (``RewardConfig.preset``)."""


def compute_reward(
    inputs: RewardInputs, cfg: RewardConfig
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """``(base, bonus, terms)`` of ``cfg.preset``; the reward is ``base + bonus``.

    ``bonus`` is the ``uncertainty`` term and ``base`` the sum of the others (for the
    thesis preset exactly :func:`reward_terms`, so the reward is eq 3.6 bit for bit);
    ``terms`` maps each of the preset's term names to its (N,) array.
    """
    preset = REWARD_PRESETS[cfg.preset]
    terms = preset.compute(inputs, cfg)
    others = [terms[t] for t in preset.terms if t != "uncertainty"]
    base = others[0]
    for t in others[1:]:
        base = base + t
    return base, terms["uncertainty"], terms


def reward_info_keys(preset: str) -> tuple[str, ...]:
    """The info keys of a preset's terms beyond ``reward_base`` and ``reward_uncertainty``
    (which every preset has: the reward is their sum): ``reward_<term>``."""
    return tuple(
        f"reward_{t}" for t in REWARD_PRESETS[preset].terms if t not in ("base", "uncertainty")
    )
