"""One simulated robot driven by continuous velocity commands, with its SLAM.

The envs' :class:`~activeslam.envs.core.Engine` steps robots with the thesis's discrete
actions; a ROS ``/cmd_vel`` is any (v, w). :class:`SimDriver` runs the same parts for
one robot on such commands: a :class:`~activeslam.sim.BatchSimulator` of one robot (its
clipping to ``max_v`` / ``max_w``, body blocking, odometry noise, LiDAR and depth camera)
and an :class:`~activeslam.slam.ActiveSlam` fed the odometry increments and LiDAR scans.
A collision (the sim's rule: any true LiDAR range < 0.21 m) puts the robot back at its
spawn and relocates the SLAM there (:meth:`ActiveSlam.relocate`: same graph and map), as
``activeslam explore`` and ``on_collision="respawn"`` do.

The spawn is the world's first spawn pose, or a seeded random free pose in a world
without one. Everything random comes from the one ``seed``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeslam.errors import WorldError
from activeslam.sim import BatchSimulator, SimConfig
from activeslam.sim.simulator import spawn_cell_clearance
from activeslam.slam import ActiveSlam, SlamConfig, se2
from activeslam.world import World, load_world

__all__ = ["SimDriver", "SimFrame"]


@dataclass
class SimFrame:
    """The robot after a step (or the reset): what the ROS topics carry."""

    step: int
    """Control steps since the start (0 = the reset)."""
    time: float
    """Simulated time [s]: ``step * dt``."""
    pose: np.ndarray
    """(3,) true pose (x, y, yaw) in the world (= ``map``) frame."""
    odom: np.ndarray
    """(3,) dead-reckoning pose from the noisy odometry, in the ``odom`` frame."""
    odom_covariance: np.ndarray
    """(3, 3) covariance of ``odom`` (x, y, yaw), world-aligned, accumulated since the
    last reset or respawn."""
    velocity: np.ndarray
    """(2,) the (v [m/s], w [rad/s]) the robot executed this step (0 when blocked)."""
    lidar: np.ndarray
    """(B,) float32 ranges [m]; ``inf`` = no return (what SLAM gets)."""
    depth: np.ndarray | None
    """(H, W) float32 z-depth [m], 0 = invalid; None when the camera is off."""
    slam_pose: np.ndarray
    """(3,) SLAM estimate (x, y, yaw) in the ``map`` frame."""
    slam_covariance: np.ndarray
    """(3, 3) its covariance (x, y, yaw), rotated into the ``map`` frame."""
    d_opt: float
    """The SLAM criterion (D-opt by default)."""
    collided: bool
    """The robot collided this step and was put back at its spawn."""
    keyframe: bool
    loop_closure: bool


class SimDriver:
    """One robot and its SLAM, stepped with (v, w) commands (see module docstring).

    Args:
        world: a world spec for :func:`~activeslam.world.load_world`, or a ``World``.
        seed: the seed of the sensor and odometry noise (and of a random spawn).
        sim: the simulator config (default: the envs' robot, LiDAR and 32x32 depth camera).
        slam: the SLAM config.
    """

    def __init__(self, world: str | World = "circuit2", seed: int = 0,
                 sim: SimConfig | None = None, slam: SlamConfig | None = None):  # fmt: skip
        from activeslam.envs.core import world_bounds

        self.world = load_world(world) if isinstance(world, str) else world
        self.config = sim or SimConfig()
        self.dt = float(self.config.robot.dt)
        rng = np.random.default_rng(seed)
        self.spawn = self._spawn_pose(rng)
        self.sim = BatchSimulator(self.world, 1, config=self.config, seed=[rng])
        lid = self.config.lidar
        self.slam = ActiveSlam(slam or SlamConfig(), lid.angles, lid.range_max,
                               map_bounds=world_bounds(self.world))  # fmt: skip
        self.n_step = 0
        self.collisions = 0
        self.distance = 0.0
        self.frame = self.reset()

    def _spawn_pose(self, rng: np.random.Generator) -> np.ndarray:
        if self.world.spawns:
            return np.asarray(self.world.spawns[0], dtype=np.float64)
        free = self.world.free_poses(spawn_cell_clearance(self.config, self.world.resolution))
        if len(free) == 0:
            raise WorldError(f"world {self.world.name!r}: no free place for the robot")
        xy = free[rng.integers(len(free))]
        return np.array([xy[0], xy[1], rng.uniform(-np.pi, np.pi)])

    def reset(self) -> SimFrame:
        """The robot at its spawn, a fresh SLAM; returns the first frame."""
        st = self.sim.reset(self.spawn[None])
        lidar = _lidar(st.lidar[0])
        self.slam.reset(st.pose[0], lidar)
        self._odom_cov = [0.0] * 6
        self.n_step = 0
        return self._frame(st, lidar, np.zeros(2), collided=False, keyframe=True, loop=False)

    def step(self, v: float, w: float) -> SimFrame:
        """One control period (``dt``) with the command (v [m/s], w [rad/s])."""
        r = self.config.robot
        before = self.sim.pose[0].copy()
        cmd = np.array([[np.clip(v, -r.max_v, r.max_v), np.clip(w, -r.max_w, r.max_w)]])
        st = self.sim.step(cmd)
        self.n_step += 1
        self.distance += float(np.hypot(*(st.pose[0, :2] - before[:2])))
        moved = cmd[0] * (not bool(st.collision_body[0]))
        if bool(st.collided[0]):
            self.collisions += 1
            st = self.sim.reset(self.spawn[None])
            lidar = _lidar(st.lidar[0])
            self.slam.relocate(st.pose[0], lidar, count_step=True)
            self._odom_cov = [0.0] * 6
            return self._frame(st, lidar, np.zeros(2), collided=True, keyframe=True, loop=False)
        lidar = _lidar(st.lidar[0])
        est = self.slam.update(st.odom_delta[0], st.odom_cov[0], lidar)
        self._odom_cov = se2.propagate(self._odom_cov, st.odom_delta[0],
                                       se2.cov_from_array(st.odom_cov[0]), q_additive=True)  # fmt: skip
        return self._frame(st, lidar, moved, collided=False, keyframe=est.keyframe,
                           loop=est.loop_closure)  # fmt: skip

    def _frame(self, st, lidar, velocity, *, collided, keyframe, loop) -> SimFrame:
        odom = st.odom[0].copy()
        slam_pose = self.slam.pose
        return SimFrame(
            step=self.n_step, time=self.n_step * self.dt, pose=st.pose[0].copy(), odom=odom,
            odom_covariance=se2.body_to_world_cov(se2.cov_to_array(self._odom_cov), odom[2]),
            velocity=np.asarray(velocity, dtype=np.float64),
            lidar=lidar, depth=None if st.depth is None else _depth(st.depth[0, 0]),
            slam_pose=slam_pose,
            slam_covariance=se2.body_to_world_cov(self.slam.covariance, slam_pose[2]),
            d_opt=float(self.slam.uncertainty()), collided=collided, keyframe=keyframe,
            loop_closure=loop,
        )  # fmt: skip


def _lidar(ranges: np.ndarray) -> np.ndarray:
    """NaN / -inf ranges read ``inf`` (no return), as the envs' sanitising does."""
    out = np.asarray(ranges, dtype=np.float32).copy()
    out[np.isnan(out) | (out == -np.inf)] = np.inf
    return out


def _depth(image: np.ndarray) -> np.ndarray:
    """Non-finite depth reads 0 (invalid), as the envs' observation does."""
    out = np.asarray(image, dtype=np.float32).copy()
    out[~np.isfinite(out)] = 0.0
    return out
