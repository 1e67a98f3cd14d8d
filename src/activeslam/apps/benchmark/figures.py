"""A benchmark's figure ``coverage.png``: coverage against steps, one line per policy.

Each policy's line is the median over its runs (every network's episodes) of the
coverage curves on a common step grid, with the band between the 25th and 75th
percentiles; a run that stopped early keeps its last coverage.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from activeslam.apps.benchmark.metrics import coverage_at

__all__ = ["coverage_bands", "coverage_figure"]


def coverage_bands(curves: list, steps: int, every: int) -> tuple[np.ndarray, np.ndarray]:
    """(grid, (3, len(grid)) median, q25, q75) of ``curves`` on ``0, every, ..., steps``."""
    grid = np.unique(np.append(np.arange(0, steps + 1, every), steps))
    values = np.array([[coverage_at(c, s) for s in grid] for c in curves])
    return grid, np.quantile(values, [0.5, 0.25, 0.75], axis=0)


def coverage_figure(path: Path, curves: dict[str, list], steps: int, every: int,
                    title: str) -> Path:  # fmt: skip
    """Write ``coverage.png``: ``curves`` maps a policy to its runs' coverage curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    for name, runs in curves.items():
        if not runs:
            continue
        grid, (med, lo, hi) = coverage_bands(runs, steps, every)
        (line,) = ax.plot(grid, 100 * med, lw=1.5, label=f"{name} ({len(runs)} runs)")
        ax.fill_between(grid, 100 * lo, 100 * hi, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("step")
    ax.set_ylabel("coverage [%] (median, IQR band)")
    ax.set_xlim(0, steps)
    ax.set_ylim(0, 100)
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
