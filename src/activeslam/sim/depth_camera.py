"""A 2.5D pinhole depth camera rendered from obstacle heights.

Defaults are close to the Kinect of the thesis's gym-gazebo TurtleBot: 60 deg
horizontal field of view (Gazebo Kinect model), vertical field of view of the
640x480 image (46.8 deg) squeezed into the 32x32 observation, camera 0.30 m
above the floor, near clip 0.05 m (the Gazebo model; a real Kinect reads nothing
below ~0.5 m: set ``near=0.5`` for that), far clip 4.0 m (the Kinect's working
range). Output: z-depth in metres, float32, (1, H, W), 0 where invalid (sky,
beyond far, nearer than near), as the thesis's NaN -> 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from activeslam.errors import ConfigError
from activeslam.sim.raycast import render_depth

__all__ = ["DepthCameraConfig", "DepthCamera"]


@dataclass(frozen=True)
class DepthCameraConfig:
    """Depth camera parameters."""

    width: int = 32
    """Image columns (the thesis resizes to 32x32)."""
    height: int = 32
    """Image rows."""
    hfov: float = math.radians(60.0)
    """Horizontal field of view [rad]."""
    vfov: float = 2 * math.atan(math.tan(math.radians(30.0)) * 480 / 640)
    """Vertical field of view [rad] (46.8 deg, the 4:3 Kinect image)."""
    mount_height: float = 0.30
    """Camera height above the floor [m]."""
    near: float = 0.05
    """Near clip [m]; nearer depths read 0."""
    far: float = 4.0
    """Far clip [m]; farther depths and the open sky read 0."""
    noise_coeff: float = 0.0
    """Depth-dependent Gaussian noise: std = noise_coeff * z^2 [1/m] (Kinect-like,
    Khoshelham & Elberink 2012 give about 0.0028); 0 disables."""

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ConfigError("camera: width and height must be >= 1")
        if not (0 < self.hfov < math.pi and 0 < self.vfov < math.pi):
            raise ConfigError("camera: hfov and vfov must lie in (0, pi)")
        if not 0 <= self.near < self.far:
            raise ConfigError("camera: need 0 <= near < far")
        if self.mount_height <= 0:
            raise ConfigError("camera.mount_height must be > 0")

    @property
    def fx(self) -> float:
        """Focal length in pixels (horizontal)."""
        return 0.5 * self.width / math.tan(0.5 * self.hfov)

    @property
    def fy(self) -> float:
        """Focal length in pixels (vertical)."""
        return 0.5 * self.height / math.tan(0.5 * self.vfov)

    def column_tangents(self) -> np.ndarray:
        """tan of each column's horizontal angle, positive to the left (column 0 is leftmost)."""
        cx = 0.5 * self.width
        return (cx - (np.arange(self.width) + 0.5)) / self.fx

    def row_tangents(self) -> np.ndarray:
        """Vertical slope of each row, positive downwards (row 0 is the top)."""
        cy = 0.5 * self.height
        return ((np.arange(self.height) + 0.5) - cy) / self.fy


class DepthCamera:
    """Batched depth camera."""

    def __init__(self, config: DepthCameraConfig):
        self.config = config
        self._col_tan = config.column_tangents().astype(np.float64)
        self._row_tan = config.row_tangents().astype(np.float64)

    def render(self, world, grid_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free depth (N, 1, H, W) float32 and labels (N, H, W) uint8.

        Labels: 0 sky/invalid, 1 floor, 2 obstacle.
        """
        c = self.config
        n = grid_poses.shape[0]
        depth = np.empty((n, 1, c.height, c.width), dtype=np.float32)
        labels = np.empty((n, c.height, c.width), dtype=np.uint8)
        render_depth(
            world.heights,
            world.resolution,
            grid_poses[:, 0],
            grid_poses[:, 1],
            grid_poses[:, 2],
            self._col_tan,
            self._row_tan,
            c.mount_height,
            c.near,
            c.far,
            depth,
            labels,
        )
        return depth, labels

    def add_noise(self, depth: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """Depth-dependent Gaussian noise on valid pixels; results outside [near, far] read 0."""
        c = self.config
        if noise is None or c.noise_coeff == 0:
            return depth
        valid = depth > 0
        noisy = depth + (c.noise_coeff * depth * depth) * noise.astype(np.float32)
        noisy = np.where(valid & (noisy >= c.near) & (noisy <= c.far), noisy, 0.0)
        return noisy.astype(np.float32)
