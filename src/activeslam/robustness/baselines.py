"""Reference policies stepped like the agents: random, forward-only, frontier.

They ignore the depth frame (random and forward act blindly; frontier plans on
each robot's own SLAM map from its LiDAR), so they are evaluated on clean
observations only and give the reference rows of the tables.
"""

from __future__ import annotations

import numpy as np

from activeslam.errors import ConfigError

__all__ = ["BASELINES", "BaselinePolicy", "make_baseline"]

BASELINES = ("random", "forward", "frontier")


class BaselinePolicy:
    """``act(env, valid) -> (N,) actions``; ``begin(seeds)`` starts a round of robot-epochs."""

    kind = "baseline"

    def __init__(self, name: str):
        if name not in BASELINES:
            raise ConfigError(f"unknown baseline {name!r}; valid: {list(BASELINES)}")
        self.name = name
        self._rngs: list[np.random.Generator] = []
        self._explorers: list = []

    def begin(self, seeds: list[int]) -> None:
        self._rngs = [np.random.default_rng([int(s), 0xBA5E]) for s in seeds]
        self._explorers = [None] * len(seeds)

    def act(self, env, valid: np.ndarray) -> np.ndarray:
        n = len(valid)
        if self.name == "forward":
            return np.zeros(n, dtype=np.int64)
        if self.name == "random":
            return np.array([int(r.integers(3)) for r in self._rngs], dtype=np.int64)
        from activeslam.slam.frontier import FrontierExplorer

        actions = np.zeros(n, dtype=np.int64)
        for i in range(n):
            if not valid[i] or self._explorers[i] is None:
                # a new episode (reset SLAM): a fresh explorer (the action is ignored
                # by the env's autoreset step anyway)
                self._explorers[i] = FrontierExplorer()
            if valid[i]:
                slam = env.slams[i]
                actions[i] = self._explorers[i].act(slam, slam.pose)
        return actions


def make_baseline(name: str) -> BaselinePolicy:
    """The baseline policy ``name`` (one of :data:`BASELINES`)."""
    return BaselinePolicy(name)
