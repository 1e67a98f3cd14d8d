"""The metrics of one benchmark episode, from its :class:`~activeslam.results.ExplorationResult`.

- ``coverage_K``: the share of the reachable free space the SLAM map knows as free
  after K steps (K = 500, 1000, 1500, and S beyond; for S < 1500: S/3, 2S/3, S), read
  off the coverage curve (linear between its points; a run that stopped early, the
  frontier policy with nothing left to explore, keeps its last value);
- ``steps_to_90``: the first curve point at 90 % coverage or more (NaN, censored, if
  never; resolution: the curve's step); ``reached_90``: 1 if it was reached, else 0;
- ``path_length`` [m] (true poses), ``collisions``, ``ate`` [m] (SLAM keyframes against
  the ground truth, :func:`activeslam.slam.metrics.ate`, no alignment), ``d_opt_final``
  (the SLAM criterion at the last step) and ``loop_closures``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["GOAL", "checkpoints", "coverage_at", "episode_metrics", "metric_names", "steps_to"]

GOAL = 0.9
"""The coverage of ``steps_to_90``."""
THESIS_STEPS = (500, 1000, 1500)


def checkpoints(steps: int) -> tuple[int, ...]:
    """The steps K of the ``coverage_K`` columns for a budget of ``steps``."""
    if steps < THESIS_STEPS[-1]:
        return tuple(sorted({max(1, round(steps / 3)), max(1, round(2 * steps / 3)), steps}))
    return THESIS_STEPS + ((steps,) if steps > THESIS_STEPS[-1] else ())


def metric_names(steps: int) -> list[str]:
    """The metric columns, in table order."""
    return [*(f"coverage_{k}" for k in checkpoints(steps)), "steps_to_90", "reached_90",
            "path_length", "collisions", "ate", "d_opt_final", "loop_closures"]  # fmt: skip


def coverage_at(curve, step: float) -> float:
    """The coverage at ``step`` of a curve of (step, coverage) points (held after the end)."""
    c = np.asarray(curve, dtype=np.float64).reshape(-1, 2)
    return float(np.interp(step, c[:, 0], c[:, 1]))


def steps_to(curve, goal: float = GOAL) -> float:
    """The first step of ``curve`` with coverage >= ``goal``; NaN if none."""
    for step, cov in curve:
        if cov >= goal:
            return float(step)
    return math.nan


def episode_metrics(result, steps: int) -> dict[str, float]:
    """The metrics of :func:`metric_names` of one run (``steps``: the budget)."""
    curve = result.coverage_curve
    reach = steps_to(curve)
    out = {f"coverage_{k}": coverage_at(curve, k) for k in checkpoints(steps)}
    out.update(
        steps_to_90=reach, reached_90=float(not math.isnan(reach)),
        path_length=float(result.distance), collisions=float(result.collisions),
        ate=float(result.ate_slam), d_opt_final=float(result.d_opt.final),
        loop_closures=float(result.loop_closures),
    )  # fmt: skip
    return out
