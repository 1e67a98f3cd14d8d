"""``activeslam benchmark``: policies compared on the same episodes of a world suite.

- :mod:`.policies`: the ``--policies`` syntax (baselines, checkpoints, groups of networks);
- :mod:`.episode`: one episode (start pose from the spawn seed, an explore-style run);
- :mod:`.metrics`: an episode's metrics (coverage at K steps, steps to 90 %, ATE, ...);
- :mod:`.store`: per-episode JSON records (resuming);
- :mod:`.tables`, :mod:`.figures`: ``episodes.csv``, ``summary.csv`` / ``.md``, ``coverage.png``;
- :mod:`.run`: :func:`run_benchmark`, the whole job (docs/benchmark.md).
"""

from activeslam.apps.benchmark.policies import BenchPolicy, parse_policies
from activeslam.apps.benchmark.run import BenchmarkOutcome, run_benchmark

__all__ = ["BenchPolicy", "BenchmarkOutcome", "parse_policies", "run_benchmark"]
