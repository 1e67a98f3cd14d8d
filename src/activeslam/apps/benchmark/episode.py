"""One benchmark episode: a policy explores one world from the episode's start pose.

The start pose is drawn from the episode's spawn seed alone (a free cell at least
``SPAWN_CLEARANCE`` from obstacles, reachable from the world's first spawn, uniform yaw;
:func:`~activeslam.apps.evaluation.protocol.reachable_poses`), so every policy starts
the same episode at the same pose. The episode runs as ``activeslam explore`` does
(:func:`~activeslam.apps.explore.explore_episode`): one robot, SLAM, and after a
collision a respawn at the start pose in the same map. The world gets the start pose as
its first spawn, so coverage counts the free space reachable from there.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from activeslam.apps.explore import episode_picture, explore_episode
from activeslam.seeding import derive_seed
from activeslam.world import World, load_world
from activeslam.world.suite import Episode

__all__ = ["COVERAGE_EVERY", "SPAWN_CLEARANCE", "episode_world", "run_episode"]

SPAWN_CLEARANCE = 0.4
"""Smallest obstacle distance of a start pose [m] (the env's ``spawn_clearance``)."""
COVERAGE_EVERY = 10
"""Steps between points of an episode's coverage curve."""
START_SALT = 0x57A27
"""Separates the start pose's stream from the episode's env and policy streams."""


def episode_world(episode: Episode) -> World:
    """The episode's world with its start pose as spawn 0 (the other spawns after it)."""
    from activeslam.apps.evaluation.protocol import reachable_poses
    from activeslam.sim import SimConfig
    from activeslam.sim.simulator import spawn_cell_clearance

    world = load_world(episode.world)
    need = max(SPAWN_CLEARANCE, spawn_cell_clearance(SimConfig(), world.resolution))
    cells = reachable_poses(world, need)
    rng = np.random.default_rng(derive_seed(episode.seed, START_SALT))
    x, y = cells[rng.integers(len(cells))]
    start = (float(x), float(y), float(rng.uniform(-math.pi, math.pi)))
    return dataclasses.replace(world, spawns=(start, *world.spawns), _free_cache={})


def _make_env(world: World, steps: int, camera):
    """One respawning robot; LiDAR only (``camera`` None) or depth frames of ``camera``."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.sim import SimConfig
    from activeslam.slam.active_slam import SlamConfig

    sim = SimConfig(render_depth=False) if camera is None else SimConfig(camera=camera)
    return ActiveSLAMVectorEnv(
        1, world=world, obs="lidar" if camera is None else "depth", sim=sim, spawn="fixed",
        spawn_index=0, on_collision="respawn", max_episode_steps=steps, coverage_interval=0,
        slam=SlamConfig(),
    )  # fmt: skip


def run_episode(policy, name: str, world: World, episode: Episode, steps: int, camera=None,
                picture: Path | None = None):  # fmt: skip
    """Run ``policy`` (labelled ``name``) on the episode; write the map ``picture`` if given."""
    env = _make_env(world, steps, camera)
    try:
        result, log = explore_episode(env, policy, name, episode.world, steps, episode.seed,
                                      progress=False, coverage_every=COVERAGE_EVERY)  # fmt: skip
        if picture is not None:
            picture.parent.mkdir(parents=True, exist_ok=True)
            episode_picture(picture, env, log, result)
    finally:
        env.close()
    return result
