"""The ROS 2 interface of the simulator and agent nodes: topics, types, frames, rates.

One table for the nodes, the MCAP recorder, the tests and docs/ros.md. Frames follow
REP 105 and the TurtleBot3 names (``map`` -> ``odom`` -> ``base_footprint`` ->
``base_scan``); the depth camera's frame is an optical frame (REP 103: z forward, x
right, y down). Rates are at the default parameters: one simulator step per LiDAR scan
at 5 Hz (the robot's control period ``dt`` = 0.2 s, the TurtleBot3 LDS rate) and the
map at 1 Hz.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "AGENT_TOPICS",
    "FRAMES",
    "MAP_RATE",
    "SIM_RATE",
    "SIM_TOPICS",
    "Topic",
    "UNCERTAINTY_FIELDS",
]

SIM_RATE = 5.0
"""Simulator steps per second by default (= 1 / dt: real time)."""
MAP_RATE = 1.0
"""``/map`` messages per second by default."""

FRAMES = {
    "map": "map",
    "odom": "odom",
    "base": "base_footprint",
    "scan": "base_scan",
    "camera": "camera_depth_optical_frame",
}
"""The frame ids (REP 105; TurtleBot3 names)."""

UNCERTAINTY_FIELDS = ("variance", "alarm", "action", "p_forward", "p_left", "p_right")
"""``/action_uncertainty``'s values in order (``std_msgs/Float32MultiArray``, one
dimension whose label lists them): Sigma[a_hat, a_hat]; the monitor's alarm (1 over its
threshold, 0 under, NaN without a threshold); the action index a_hat; mu of each action."""


@dataclass(frozen=True)
class Topic:
    """One topic: name, ROS 2 type, frame id, rate at the default parameters."""

    name: str
    type: str
    """``package/msg/Name``."""
    frame: str | None
    """The header's frame id (None: no header, or several frames)."""
    rate: float | None
    """Messages per second at the default parameters (None: once, latched)."""
    qos: str
    """``reliable`` (depth 10, volatile) or ``latched`` (transient local, depth 1)."""
    about: str


SIM_TOPICS = (
    Topic("/scan", "sensor_msgs/msg/LaserScan", FRAMES["scan"], SIM_RATE, "reliable",
          "360 LiDAR ranges [m], -pi..pi counter-clockwise; inf = no return"),
    Topic("/odom", "nav_msgs/msg/Odometry", FRAMES["odom"], SIM_RATE, "reliable",
          "noisy wheel odometry, child frame base_footprint; twist = executed (v, w)"),
    Topic("/tf", "tf2_msgs/msg/TFMessage", None, SIM_RATE, "reliable",
          "map -> odom (from the SLAM estimate) and odom -> base_footprint (odometry)"),
    Topic("/tf_static", "tf2_msgs/msg/TFMessage", None, None, "latched",
          "base_footprint -> base_scan and base_footprint -> camera_depth_optical_frame"),
    Topic("/camera/depth/image_raw", "sensor_msgs/msg/Image", FRAMES["camera"], SIM_RATE,
          "reliable", "32x32 32FC1 z-depth [m]; NaN = no valid return (REP 118)"),
    Topic("/map", "nav_msgs/msg/OccupancyGrid", FRAMES["map"], MAP_RATE, "latched",
          "the SLAM occupancy grid: -1 unknown, 0 free, 100 occupied"),
    Topic("/pose_covariance", "geometry_msgs/msg/PoseWithCovarianceStamped", FRAMES["map"],
          SIM_RATE, "reliable", "the SLAM pose estimate and its covariance (x, y, yaw)"),
)  # fmt: skip
"""What ``activeslam ros sim`` publishes; it subscribes to ``/cmd_vel``."""

AGENT_TOPICS = (
    Topic("/cmd_vel", "geometry_msgs/msg/Twist", None, SIM_RATE, "reliable",
          "the chosen action's (v, w): one per depth frame"),
    Topic("/action_uncertainty", "std_msgs/msg/Float32MultiArray", None, SIM_RATE, "reliable",
          "variance, alarm, action, p_forward, p_left, p_right (UNCERTAINTY_FIELDS)"),
)  # fmt: skip
"""What ``activeslam ros agent`` publishes (one message per depth frame it receives)."""
