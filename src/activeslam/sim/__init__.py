"""Fast batched simulator of the thesis's TurtleBot: kinematics, odometry, LiDAR, depth camera."""

from activeslam.sim.depth_camera import DepthCamera, DepthCameraConfig
from activeslam.sim.lidar import Lidar, LidarConfig
from activeslam.sim.odometry import OdometryConfig
from activeslam.sim.robot import BODY_RADIUS, THESIS_ACTIONS, ActionSet, RobotConfig
from activeslam.sim.simulator import BatchSimulator, SimConfig, SimStep

__all__ = [
    "BODY_RADIUS",
    "THESIS_ACTIONS",
    "ActionSet",
    "BatchSimulator",
    "DepthCamera",
    "DepthCameraConfig",
    "Lidar",
    "LidarConfig",
    "OdometryConfig",
    "RobotConfig",
    "SimConfig",
    "SimStep",
]
