"""The engine both environments share: N robots, one batched simulator, one SLAM each.

:class:`ActiveSLAMEnv` is this engine with N = 1 and :class:`ActiveSLAMVectorEnv`
with N robots, so sub-environment ``i`` of a vector env runs the same code, on the
same numbers, as a single env seeded the same way (tested bit for bit).

Per robot ``i`` the engine holds a Gymnasium ``np_random`` generator (the single
env's own, or the vector env's ``i``-th). Every reset of robot ``i`` draws, in this
order, from that generator only: the spawn pose (``random`` mode), then the seed
of the simulator robot's noise generator (``sim.set_rng``). Nothing else is random.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from activeslam.envs.config import EnvConfig
from activeslam.envs.reward import REWARD_PRESETS, RewardInputs, compute_reward
from activeslam.errors import ConfigError
from activeslam.seeding import SEED_HIGH
from activeslam.sim import THESIS_ACTIONS, BatchSimulator
from activeslam.slam import ActiveSlam
from activeslam.world import World, load_world

__all__ = ["Engine", "EngineStep", "known_cells", "world_bounds"]


@dataclass
class EngineStep:
    """One step (or reset) of all N robots; arrays with a first axis N, freshly allocated."""

    depth: np.ndarray | None
    """(N, 1, H, W) float32 z-depth [m], non-finite values replaced by 0."""
    lidar: np.ndarray
    """(N, B) float32 ranges [m], no return = ``inf`` (what SLAM gets)."""
    reward: np.ndarray
    """(N,) float64 reward of the configured preset (default ``thesis``, eq 3.6):
    ``reward_base + reward_uncertainty``."""
    reward_base: np.ndarray
    """(N,) the reward's terms other than ``uncertainty``, summed (thesis: -100, 1 or -0.1)."""
    reward_uncertainty: np.ndarray
    """(N,) the reward's uncertainty term (thesis: tanh(eta / D-opt), 0 on a collision)."""
    reward_terms: dict[str, np.ndarray]
    """Each term of the preset by name ((N,) arrays; 0 on a reset)."""
    terminated: np.ndarray
    """(N,) bool: the episode ended in a collision (``on_collision="terminate"``)."""
    collided: np.ndarray
    """(N,) bool: the robot collided this step (with ``on_collision="respawn"`` it is
    back at a spawn, in the same episode and SLAM map)."""
    truncated: np.ndarray
    """(N,) bool: the episode reached ``max_episode_steps``."""
    d_opt: np.ndarray
    """(N,) the SLAM uncertainty the reward used (D-opt of the pose covariance, or of the
    graph when ``SlamConfig.graph_criterion``)."""
    coverage: np.ndarray
    """(N,) fraction of the world's free space the SLAM map has seen (at the last keyframe)."""
    pose: np.ndarray
    """(N, 3) true pose (x, y, yaw)."""
    pose_estimate: np.ndarray
    """(N, 3) SLAM estimate (x, y, yaw)."""
    odometry: np.ndarray
    """(N, 3) dead-reckoning pose from the noisy odometry (x, y, yaw)."""
    distance: np.ndarray
    """(N,) path length the robot drove in the current episode [m] (true poses)."""
    pose_covariance: np.ndarray
    """(N, 3, 3) SLAM covariance, (x, y, theta) tangent order (GTSAM Pose2)."""
    keyframe: np.ndarray
    """(N,) bool: SLAM added a keyframe this step."""
    loop_closure: np.ndarray
    """(N,) bool: SLAM closed a loop this step."""
    n_nonfinite: np.ndarray
    """(N,) int: NaN/Inf sensor values replaced this step (depth -> 0, LiDAR NaN -> inf)."""
    episode_step: np.ndarray
    """(N,) int: steps taken in the current episode."""


def known_cells(slam: ActiveSlam) -> int:
    """Cells of ``slam``'s occupancy grid classed free or occupied (as its
    ``occupancy_map()``: not -1); rebuilds the map first after a loop closure."""
    logodds = slam.logodds()
    grid = slam.grid
    return int(
        np.count_nonzero(logodds < grid.free_below)
        + np.count_nonzero(logodds > grid.occupied_above)
    )


def world_bounds(world: World) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of the world's map [m]: the SLAM map covers the world."""
    rows, cols = world.shape
    xs, ys = world.grid_to_world(np.array([0, cols, 0, cols]), np.array([0, 0, rows, rows]))
    return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())


class Engine:
    """N robots of the ActiveSLAM task (see module docstring).

    Args:
        config: the env configuration.
        n: number of robots.
        world: a loaded world, or ``None`` to load ``config.world``.
        record_trajectory: keep each episode's true poses (for rendering).
    """

    def __init__(
        self,
        config: EnvConfig,
        n: int,
        world: World | None = None,
        record_trajectory: bool = False,
    ):
        self.config = config
        self.n = n
        self.world = load_world(config.world) if world is None else world
        self.sim = BatchSimulator(self.world, n, config=config.sim, seed=list(range(n)))
        lid = config.sim.lidar
        self.range_max = float(lid.range_max)
        self.depth_far = float(config.sim.camera.far)
        bounds = world_bounds(self.world)
        self.slams = [
            ActiveSlam(config.slam, lid.angles, lid.range_max, map_bounds=bounds) for _ in range(n)
        ]
        self.actions = THESIS_ACTIONS
        self._velocity = np.asarray(THESIS_ACTIONS.commands, dtype=np.float64)
        self._turning = THESIS_ACTIONS.is_turn(np.arange(len(THESIS_ACTIONS)))
        self.reward_preset = REWARD_PRESETS[config.reward.preset]
        self._track_map = self.reward_preset.needs_map
        self._cell_area = float(config.slam.map_resolution) ** 2
        self._known = np.zeros(n, dtype=np.int64)
        """Known (free or occupied) cells of each robot's SLAM map, when the reward needs it."""
        self._spawns = self._spawn_table()
        # Per-robot episode state.
        self.episode_step = np.zeros(n, dtype=np.int64)
        self.episodes = np.zeros(n, dtype=np.int64)
        self.coverage = np.zeros(n)
        self._kf_count = np.zeros(n, dtype=np.int64)
        self._pose_est = np.zeros((n, 3))
        self._pose_cov = np.zeros((n, 3, 3))
        self._d_opt = np.zeros(n)
        self._kf = np.zeros(n, dtype=bool)
        self._lc = np.zeros(n, dtype=bool)
        self.distance = np.zeros(n)
        self.slam_seconds = np.zeros(n)
        """Wall time spent in each robot's SLAM updates since the engine was made [s]."""
        self._rngs: list[np.random.Generator | None] = [None] * n
        self.last_depth: np.ndarray | None = None
        self.record_trajectory = record_trajectory
        cap = config.max_episode_steps + 1
        self._traj = np.zeros((n, cap, 3)) if record_trajectory else None
        self._traj_len = np.zeros(n, dtype=np.int64)

    # ----------------------------------------------------------------- spawns
    def _spawn_table(self):
        """The spawn poses ``_spawn_pose`` draws from, each with room for the robot.

        A spawn must lie inside the map on a free, known cell with the robot's
        collision distance plus ``SPAWN_MARGIN`` free around it; the map border counts
        as an obstacle (the simulator's LiDAR and collisions see it as a wall).
        ``random``: the cells at least ``spawn_clearance`` (and that room) from
        obstacles and the border; ``fixed`` / ``cycle``: the world's listed spawns,
        checked. A world without such a place is a ``WorldError``.
        """
        from activeslam.errors import WorldError
        from activeslam.sim.simulator import (
            SPAWN_MARGIN,
            collision_distance,
            spawn_cell_clearance,
        )

        cfg, w = self.config, self.world
        if cfg.spawn in ("fixed", "cycle") and not w.spawns:
            raise ConfigError(f"world {w.name!r} has no spawn poses; use spawn='random'")
        if cfg.spawn == "fixed" and not 0 <= cfg.spawn_index < len(w.spawns):
            raise ConfigError(
                f"spawn_index={cfg.spawn_index} out of range: world {w.name!r} has "
                f"{len(w.spawns)} spawn(s)"
            )
        reach = collision_distance(cfg.sim.robot)
        if cfg.spawn == "random":
            need = max(cfg.spawn_clearance, spawn_cell_clearance(cfg.sim, w.resolution))
            free = w.free_poses(need)
            if len(free) == 0:
                best, x, y = w.most_clear()
                hint = (
                    "lower spawn_clearance"
                    if best >= spawn_cell_clearance(cfg.sim, w.resolution)
                    else "the robot does not fit anywhere"
                )
                raise WorldError(
                    f"world {w.name!r}: no free cell inside the map is {need:.3g} m from "
                    f"obstacles and the map border (spawn_clearance {cfg.spawn_clearance} m; the "
                    f"robot collides within {reach:.3g} m); the most is {best:.3g} m at "
                    f"({x:.3f}, {y:.3f}): {hint}"
                )
            return free
        spawns = np.asarray(w.spawns, dtype=np.float64)
        used = [cfg.spawn_index] if cfg.spawn == "fixed" else list(range(len(spawns)))
        clear = self.sim.clearance_at(spawns[used])
        for i, c in zip(used, clear, strict=True):
            if c < reach + SPAWN_MARGIN:
                x, y = spawns[i, 0], spawns[i, 1]
                raise WorldError(
                    f"world {w.name!r}: spawn {i} at ({x:.3f}, {y:.3f}) is {c:.3g} m from an "
                    f"obstacle or the map border; the robot needs {reach + SPAWN_MARGIN:.3g} m "
                    f"(it collides within {reach:.3g} m)"
                )
        return spawns

    def _spawn_pose(self, i: int, rng: np.random.Generator) -> np.ndarray:
        mode = self.config.spawn
        if mode == "fixed":
            return self._spawns[self.config.spawn_index].copy()
        if mode == "cycle":
            return self._spawns[self.episodes[i] % len(self._spawns)].copy()
        xy = self._spawns[rng.integers(len(self._spawns))]
        yaw = rng.uniform(-math.pi, math.pi)
        return np.array([xy[0], xy[1], yaw])

    # ------------------------------------------------------------------ reset
    def reset(
        self,
        index: Sequence[int],
        rngs: Sequence[np.random.Generator],
        poses: np.ndarray | None = None,
        reseeded: bool = False,
    ) -> EngineStep:
        """Start new episodes for robots ``index``, drawing from their ``rngs``.

        ``reseeded``: the rngs were just seeded, so the episode count (which
        ``spawn="cycle"`` follows) restarts too and the seed fixes everything.

        Other robots are untouched: their simulator noise generators are restored
        after the (all-robot) sensor pass of ``BatchSimulator.reset``. Rows of
        robots outside ``index`` in the returned step are meaningless.
        """
        index = [int(i) for i in index]
        if reseeded:
            self.episodes[index] = 0
        start = np.empty((len(index), 3))
        for k, (i, rng) in enumerate(zip(index, rngs, strict=True)):
            start[k] = self._spawn_pose(i, rng) if poses is None else np.asarray(poses[k], float)
            self.sim.set_rng(i, np.random.default_rng(int(rng.integers(SEED_HIGH))))
            self._rngs[i] = rng
        others = [j for j in range(self.n) if j not in set(index)]
        saved = [self.sim.rngs[j].bit_generator.state for j in others]
        st = self.sim.reset(start, index=np.asarray(index))
        for j, state in zip(others, saved, strict=True):
            self.sim.rngs[j].bit_generator.state = state
        depth, lidar, n_bad = self._sanitise(st.depth, st.lidar)
        for i in index:
            self._restart(i, st.pose[i], lidar[i])
        if self._traj is not None:
            self._traj[index, 0] = st.pose[index]
            self._traj_len[index] = 1
        self.last_depth = depth
        zeros, false = np.zeros(self.n), np.zeros(self.n, dtype=bool)
        terms = {t: np.zeros(self.n) for t in self.reward_preset.terms}
        return self._snapshot(
            st, depth, lidar, n_bad, zeros, zeros.copy(), terms, false, false.copy()
        )

    def _restart(self, i: int, pose: np.ndarray, scan: np.ndarray) -> None:
        """A new episode of robot ``i`` at ``pose``: a fresh SLAM and counters."""
        slam = self.slams[i]
        slam.reset(pose, scan)
        self._pose_est[i] = slam.pose
        self._pose_cov[i] = slam.covariance
        self._d_opt[i] = slam.uncertainty()
        self.coverage[i] = slam.coverage(self.world) if self.config.coverage_interval else 0.0
        if self._track_map:
            self._known[i] = known_cells(slam)
        self.episode_step[i] = 0
        self.episodes[i] += 1
        self._kf_count[i] = 0
        self.distance[i] = 0.0
        self._kf[i] = self._lc[i] = False

    def _snapshot(
        self, st, depth, lidar, n_bad, base, bonus, terms, terminated, collided
    ) -> EngineStep:
        """The step's arrays plus copies of the engine's per-robot state."""
        return EngineStep(
            depth=depth,
            lidar=lidar,
            reward=base + bonus,
            reward_base=base,
            reward_uncertainty=bonus,
            reward_terms=terms,
            terminated=terminated,
            collided=collided,
            truncated=self.episode_step >= self.config.max_episode_steps,
            d_opt=self._d_opt.copy(),
            coverage=self.coverage.copy(),
            pose=st.pose,
            pose_estimate=self._pose_est.copy(),
            odometry=st.odom.copy(),
            distance=self.distance.copy(),
            pose_covariance=self._pose_cov.copy(),
            keyframe=self._kf.copy(),
            loop_closure=self._lc.copy(),
            n_nonfinite=n_bad,
            episode_step=self.episode_step.copy(),
        )

    # ------------------------------------------------------------------- step
    def step(self, actions: np.ndarray, active: np.ndarray | None = None) -> EngineStep:
        """Advance all robots with integer ``actions`` (N,), already validated.

        SLAM and coverage are updated only for robots in ``active`` (default all):
        the vector env's autoresetting robots are stepped by the simulator (it moves
        all robots at once) but reset right after, so their SLAM is skipped. With
        ``on_collision="respawn"`` a robot that collided is put back at a spawn and its
        SLAM relocated there (:meth:`ActiveSlam.relocate`: same graph and map) instead.
        """
        before = self.sim.pose.copy()
        st = self.sim.step(self._velocity[actions])
        self.distance += np.hypot(*(st.pose[:, :2] - before[:, :2]).T)
        collided = st.collided.copy()
        respawn = collided & (self.config.on_collision == "respawn")
        if active is not None:
            respawn &= active
        depth, lidar, n_bad = self._sanitise(st.depth, st.lidar)
        d_opt_prev = self._d_opt.copy()
        known_prev = self._known.copy()
        self._kf[:] = False
        self._lc[:] = False
        for i in range(self.n):
            if (active is None or active[i]) and not respawn[i]:
                self._update_slam(i, st.odom_delta[i], st.odom_cov[i], lidar[i])
        if respawn.any():
            st, depth, lidar, n_bad = self._respawn(
                np.flatnonzero(respawn), st, depth, lidar, n_bad
            )
        inputs = RewardInputs(
            collided=collided,
            turning=self._turning[actions],
            uncertainty=self._d_opt,
            uncertainty_prev=d_opt_prev,
            new_area=(self._known - known_prev) * self._cell_area if self._track_map else None,
            loop_closure=self._lc,
        )
        base, bonus, terms = compute_reward(inputs, self.config.reward)
        self.episode_step += 1
        self._record_trajectory(st.pose)
        self.last_depth = depth
        terminated = collided & (self.config.on_collision == "terminate")
        return self._snapshot(st, depth, lidar, n_bad, base, bonus, terms, terminated, collided)

    def _update_slam(self, i: int, odom_delta, odom_cov, scan) -> None:
        """One SLAM step of robot ``i``; coverage every ``coverage_interval`` keyframes."""
        t0 = time.perf_counter()
        slam = self.slams[i]
        est = slam.update(odom_delta, odom_cov, scan)
        self._d_opt[i] = est.uncertainty
        self._pose_est[i] = est.pose
        self._pose_cov[i] = est.covariance
        if est.keyframe:
            self._kf[i] = True
            self._kf_count[i] += 1
            interval = self.config.coverage_interval
            if interval and self._kf_count[i] % interval == 0:
                self.coverage[i] = slam.coverage(self.world)
            if self._track_map:  # the map changes at keyframes only
                self._known[i] = known_cells(slam)
        self._lc[i] = est.loop_closure
        self.slam_seconds[i] += time.perf_counter() - t0

    def _respawn(self, index: np.ndarray, st, depth, lidar, n_bad):
        """Put robots ``index`` back at a spawn after a collision; their SLAM relocates there."""
        poses = np.array([self._spawn_pose(int(i), self._rngs[i]) for i in index])
        st = self.sim.reset(poses, index=index)
        depth_r, lidar_r, bad_r = self._sanitise(st.depth, st.lidar)
        for i in index:
            t0 = time.perf_counter()
            slam = self.slams[i]
            slam.relocate(st.pose[i], lidar_r[i], count_step=True)
            self._pose_est[i] = slam.pose
            self._pose_cov[i] = slam.covariance
            self._d_opt[i] = slam.uncertainty()
            if self._track_map:
                self._known[i] = known_cells(slam)
            self.slam_seconds[i] += time.perf_counter() - t0
        if depth is not None:
            depth = depth.copy()
            depth[index] = depth_r[index]
        lidar = lidar.copy()
        lidar[index] = lidar_r[index]
        n_bad = n_bad.copy()
        n_bad[index] += bad_r[index]
        return st, depth, lidar, n_bad

    def _record_trajectory(self, pose: np.ndarray) -> None:
        if self._traj is not None:
            cols = np.minimum(self._traj_len, self._traj.shape[1] - 1)
            self._traj[np.arange(self.n), cols] = pose
            self._traj_len = cols + 1

    # -------------------------------------------------------------- sensors
    @staticmethod
    def _sanitise(depth: np.ndarray | None, lidar: np.ndarray):
        """Replace NaN/Inf depth by 0 (thesis: NaN -> 0) and NaN/-inf LiDAR by inf (no return).

        Returns (depth, lidar, per-robot count of replaced values). ``+inf`` LiDAR
        ranges are the valid no-return reading and are not counted.
        """
        n = lidar.shape[0]
        counts = np.zeros(n, dtype=np.int64)
        if depth is not None:
            bad = ~np.isfinite(depth)
            if bad.any():
                depth = np.where(bad, np.float32(0.0), depth)
                counts += bad.reshape(n, -1).sum(axis=1)
        with np.errstate(invalid="ignore"):  # inf + -inf
            total = float(lidar.sum())  # NaN or -inf iff a NaN or -inf is present
        if math.isnan(total) or total == -math.inf:
            bad = np.isnan(lidar) | (lidar == -np.inf)
            lidar = np.where(bad, np.float32(np.inf), lidar)
            counts += bad.sum(axis=1)
        return depth, lidar, counts

    def lidar_observation(self, lidar: np.ndarray) -> np.ndarray:
        """LiDAR ranges as observed: no return (inf) reads ``range_max``."""
        return np.minimum(lidar, np.float32(self.range_max))

    def trajectory(self, i: int) -> np.ndarray:
        """True poses of robot ``i``'s current episode (needs ``record_trajectory``)."""
        if self._traj is None:
            return np.zeros((0, 3))
        return self._traj[i, : self._traj_len[i]]
