"""Training across worlds: which world of a suite each training epoch runs in.

With ``TrainConfig.worlds`` set, epoch ``e`` draws one world of the suite uniformly
from a generator seeded by ``(seed, WORLD_SALT, e)``; all robots move to it and reset.
The draw depends on the seed and the epoch alone, so a resumed run draws the same
worlds as an uninterrupted one. One world per epoch for all robots is the honest
granularity: the robots share one batched simulator, which holds one world. Worlds
are loaded on demand and only the last ``CACHE_SIZE`` are kept (a suite may name a
thousand procedural worlds).
"""

from __future__ import annotations

import warnings
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any

import numpy as np

from activeslam.errors import ConfigError, WorldError
from activeslam.seeding import derive_seed

__all__ = ["WorldSchedule", "check_heldout", "heldout_overlap", "parse_worlds", "suite_env"]

WORLD_SALT = 0x3019_D5
"""Separates the epochs' world draws from the other streams of the training seed."""
CACHE_SIZE = 4
"""Loaded worlds kept (least recently used dropped first)."""
SUITE_SPAWN = "random"
SUITE_ACTUATION_NOISE = 0.05
"""Protocol v2's wheel noise, the default of a run across worlds."""


def parse_worlds(text: str):
    """The :class:`~activeslam.world.suite.Suite` of ``worlds``; ConfigError naming the field."""
    from activeslam.world.suite import parse_suite

    try:
        return parse_suite(text, where="worlds")
    except WorldError as exc:
        raise ConfigError(str(exc)) from None


def heldout_overlap(text: str) -> list[str]:
    """The worlds the suite ``text`` shares with the named ``heldout`` suite."""
    from activeslam.world.suite import overlap, parse_suite

    return overlap(parse_worlds(text), parse_suite("heldout"))


def check_heldout(text: str, *, strict: bool = False) -> None:
    """Warn in one line (``strict``: ConfigError) if ``worlds`` overlaps ``heldout``."""
    shared = heldout_overlap(text)
    if not shared:
        return
    msg = f"worlds {text!r} overlaps the heldout suite in {', '.join(shared)}"
    if strict:
        raise ConfigError(msg)
    warnings.warn(msg + " (held-out results on those worlds are not held out)", stacklevel=2)


def suite_env(env: Mapping[str, Any]) -> dict[str, Any]:
    """Env keyword arguments of a run across worlds: ``env`` with ``spawn: random`` and
    ``sim.robot.actuation_noise: 0.05`` (protocol v2) unless ``env`` sets them."""
    out = dict(env)
    out.setdefault("spawn", SUITE_SPAWN)
    sim = out.get("sim", {})
    if not isinstance(sim, Mapping):  # a SimConfig object: stated in full
        return out
    sim = dict(sim)
    robot = sim.get("robot", {})
    if isinstance(robot, Mapping):
        sim["robot"] = {"actuation_noise": SUITE_ACTUATION_NOISE, **robot}
    out["sim"] = sim
    return out


class WorldSchedule:
    """The world of each epoch of a run across the suite ``worlds`` (module docstring)."""

    def __init__(self, worlds: str, seed: int, cache_size: int = CACHE_SIZE):
        self.suite = parse_worlds(worlds)
        self.seed = int(seed)
        self.cache_size = max(1, int(cache_size))
        self._cache: OrderedDict[str, Any] = OrderedDict()

    def spec(self, epoch: int) -> str:
        """The world spec of ``epoch``."""
        rng = np.random.default_rng(derive_seed(self.seed, WORLD_SALT, epoch))
        return self.suite.sample(rng)

    def load(self, spec: str):
        """The :class:`~activeslam.world.World` of ``spec``, from the cache when there."""
        if spec in self._cache:
            self._cache.move_to_end(spec)
            return self._cache[spec]
        from activeslam.world import load_world

        world = load_world(spec)
        self._cache[spec] = world
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return world
