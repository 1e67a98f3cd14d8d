"""A 360-beam planar LiDAR (TurtleBot3 LDS-01-like defaults)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError
from activeslam.sim.raycast import cast_lidar, lidar_skip_field

__all__ = ["LidarConfig", "Lidar"]


@dataclass(frozen=True)
class LidarConfig:
    """LiDAR parameters."""

    n_beams: int = 360
    """Beams over the field of view, counter-clockwise from ``angle_min``."""
    angle_min: float = -np.pi
    """First beam angle relative to the heading [rad]."""
    fov: float = 2 * np.pi
    """Angular span [rad]; beams are spaced ``fov / n_beams``."""
    range_min: float = 0.12
    """Shortest valid range [m]; nearer returns read ``inf`` (no valid return)."""
    range_max: float = 3.5
    """Longest range [m]; no return reads ``inf`` (ROS LaserScan convention)."""
    noise_std: float = 0.01
    """Gaussian range noise [m]."""
    mount_height: float = 0.2
    """Scan plane height [m]: only obstacles taller than this are seen."""

    def __post_init__(self) -> None:
        if self.n_beams < 1:
            raise ConfigError(f"lidar.n_beams must be >= 1, got {self.n_beams}")
        if not 0 <= self.range_min < self.range_max:
            raise ConfigError("lidar: need 0 <= range_min < range_max")
        if self.noise_std < 0:
            raise ConfigError(f"lidar.noise_std must be >= 0, got {self.noise_std}")

    @property
    def angles(self) -> np.ndarray:
        """Beam angles relative to the heading [rad]."""
        return self.angle_min + np.arange(self.n_beams) * (self.fov / self.n_beams)


class Lidar:
    """Batched LiDAR: true ranges by ray casting, then noise and range limits."""

    def __init__(self, config: LidarConfig):
        self.config = config
        self.angles = config.angles.astype(np.float64)
        self._skip: dict[int, np.ndarray] = {}

    def skip_field(self, world) -> np.ndarray:
        """Sphere-tracing jumps for ``world`` (computed once per world)."""
        key = id(world.heights)
        if key not in self._skip:
            self._skip = {key: lidar_skip_field(world.heights, self.config.mount_height)}
        return self._skip[key]

    def true_ranges(self, world, grid_poses: np.ndarray) -> np.ndarray:
        """Noise-free ranges (N, B) [m] to the first obstacle; ``inf`` beyond range_max."""
        n = grid_poses.shape[0]
        out = np.empty((n, self.config.n_beams), dtype=np.float32)
        cast_lidar(
            world.heights,
            self.skip_field(world),
            world.resolution,
            grid_poses[:, 0],
            grid_poses[:, 1],
            grid_poses[:, 2],
            self.angles,
            self.config.range_max,
            self.config.mount_height,
            out,
        )
        return out

    def measure(self, true: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Measured ranges from true ones and standard-normal ``noise`` of the same shape."""
        c = self.config
        z = true if noise is None or c.noise_std == 0 else true + c.noise_std * noise
        z = z.astype(np.float32, copy=True)
        z[(z < c.range_min) | (z > c.range_max) | ~np.isfinite(z)] = np.inf
        return z
