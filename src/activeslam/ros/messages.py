"""Simulator state as ROS 2 messages, in plain dicts (field names of the ROS types).

No ROS import: the same dicts become rclpy messages in the nodes
(:func:`activeslam.ros.interfaces.to_ros`) and CDR records in MCAP files
(:mod:`activeslam.ros.record`), so what a node publishes and what a recording holds are
one function's output. Arrays are ``array.array`` / ``bytes`` (what both sides take
fastest); times are seconds, converted to ``builtin_interfaces/Time``.

Conventions: poses (x, y, yaw) in SI units, REP 103 axes; a 3x3 (x, y, yaw) covariance
fills the 6x6 ROS covariance at rows/columns (0, 1, 5), the others 0 (the robot is
planar); depth images are ``32FC1`` metres with NaN for no valid return (REP 118), the
sim's 0.
"""

from __future__ import annotations

import array
import math
from collections.abc import Sequence

import numpy as np

from activeslam.ros.topics import FRAMES, UNCERTAINTY_FIELDS

__all__ = [
    "OPTICAL_ROTATION",
    "action_uncertainty",
    "covariance6",
    "depth_image",
    "depth_from_image",
    "header",
    "laser_scan",
    "occupancy_grid",
    "odometry",
    "pose_with_covariance",
    "quaternion",
    "map_to_odom",
    "sim_messages",
    "static_transforms",
    "stamp",
    "tf_message",
    "transform",
    "twist",
    "yaw_of",
]

OPTICAL_ROTATION = (-0.5, 0.5, -0.5, 0.5)
"""(x, y, z, w) of a body frame (x forward, y left, z up) to an optical frame (z forward,
x right, y down): roll -pi/2, yaw -pi/2."""
_PLANAR = (0, 1, 5)  # x, y, yaw in the ROS (x, y, z, roll, pitch, yaw) order


def stamp(t: float) -> dict:
    """``builtin_interfaces/Time`` of ``t`` seconds (>= 0)."""
    ns = int(round(float(t) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(t: float, frame: str) -> dict:
    return {"stamp": stamp(t), "frame_id": frame}


def quaternion(yaw: float) -> dict:
    """The rotation by ``yaw`` about z."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw), "w": math.cos(0.5 * yaw)}


def yaw_of(q) -> float:
    """The yaw of a quaternion (a dict or an object with x, y, z, w)."""
    get = q.get if isinstance(q, dict) else lambda k: getattr(q, k)
    x, y, z, w = (float(get(k)) for k in "xyzw")
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _pose(x: float, y: float, yaw: float) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": 0.0}, "orientation": quaternion(yaw)}


def covariance6(cov3: np.ndarray) -> list[float]:
    """The 6x6 row-major ROS covariance of a planar (x, y, yaw) covariance."""
    out = np.zeros((6, 6))
    out[np.ix_(_PLANAR, _PLANAR)] = np.asarray(cov3, dtype=np.float64).reshape(3, 3)
    return out.ravel().tolist()


def laser_scan(t: float, ranges: np.ndarray, lidar, scan_time: float) -> dict:
    """``sensor_msgs/LaserScan`` of one scan (``lidar`` a :class:`~activeslam.sim.LidarConfig`)."""
    inc = float(lidar.fov) / int(lidar.n_beams)
    return {
        "header": header(t, FRAMES["scan"]),
        "angle_min": float(lidar.angle_min),
        "angle_max": float(lidar.angle_min) + inc * (int(lidar.n_beams) - 1),
        "angle_increment": inc,
        "time_increment": 0.0,
        "scan_time": float(scan_time),
        "range_min": float(lidar.range_min),
        "range_max": float(lidar.range_max),
        "ranges": array.array("f", np.asarray(ranges, dtype=np.float32).tobytes()),
        "intensities": array.array("f"),
    }


def odometry(t: float, pose: np.ndarray, cov3: np.ndarray, velocity: np.ndarray) -> dict:
    """``nav_msgs/Odometry``: the odometry pose in ``odom``, the twist in ``base_footprint``."""
    v, w = (float(c) for c in velocity)
    return {
        "header": header(t, FRAMES["odom"]),
        "child_frame_id": FRAMES["base"],
        "pose": {"pose": _pose(*pose), "covariance": covariance6(cov3)},
        "twist": {
            "twist": {"linear": {"x": v, "y": 0.0, "z": 0.0},
                      "angular": {"x": 0.0, "y": 0.0, "z": w}},
            "covariance": [0.0] * 36,
        },
    }  # fmt: skip


def transform(t: float, parent: str, child: str, xyz: Sequence[float], rotation) -> dict:
    """``geometry_msgs/TransformStamped``; ``rotation`` a yaw [rad] or an (x, y, z, w)."""
    if np.isscalar(rotation):
        q = quaternion(float(rotation))
    else:
        q = dict(zip("xyzw", map(float, rotation), strict=True))
    x, y, z = (float(c) for c in xyz)
    return {
        "header": header(t, parent),
        "child_frame_id": child,
        "transform": {"translation": {"x": x, "y": y, "z": z}, "rotation": q},
    }


def tf_message(transforms: Sequence[dict]) -> dict:
    """``tf2_msgs/TFMessage``."""
    return {"transforms": list(transforms)}


def map_to_odom(slam_pose: np.ndarray, odom_pose: np.ndarray) -> tuple[float, float, float]:
    """T_map_odom = T_map_base (SLAM) * T_odom_base^-1 (odometry), as (x, y, yaw)."""
    from activeslam.slam import se2

    return se2.compose(tuple(map(float, slam_pose)), se2.inverse(tuple(map(float, odom_pose))))


def static_transforms(t: float, sim) -> dict:
    """``/tf_static``: the LiDAR and the depth camera on the base (``sim`` a SimConfig)."""
    return tf_message([
        transform(t, FRAMES["base"], FRAMES["scan"], (0, 0, sim.lidar.mount_height), 0.0),
        transform(t, FRAMES["base"], FRAMES["camera"], (0, 0, sim.camera.mount_height),
                  OPTICAL_ROTATION),
    ])  # fmt: skip


def depth_image(t: float, depth: np.ndarray) -> dict:
    """``sensor_msgs/Image`` ``32FC1`` of an (H, W) z-depth image [m]; 0 becomes NaN."""
    img = np.asarray(depth, dtype="<f4").copy()
    img[~(img > 0)] = np.nan
    h, w = img.shape
    return {
        "header": header(t, FRAMES["camera"]),
        "height": h,
        "width": w,
        "encoding": "32FC1",
        "is_bigendian": 0,
        "step": 4 * w,
        "data": img.tobytes(),
    }


def depth_from_image(msg) -> np.ndarray:
    """The (H, W) float32 metres of a ``32FC1`` / ``16UC1`` [mm] image (a dict or a
    message); every non-finite or non-positive pixel reads 0 (the agent's invalid)."""
    get = msg.get if isinstance(msg, dict) else lambda k: getattr(msg, k)
    h, w, enc = int(get("height")), int(get("width")), str(get("encoding"))
    big = bool(get("is_bigendian"))
    kinds = {"32FC1": "f4", "16UC1": "u2"}
    if enc not in kinds:
        raise ValueError(f"depth image encoding {enc!r}: expected 32FC1 or 16UC1")
    dtype = np.dtype((">" if big else "<") + kinds[enc])
    rows = np.frombuffer(bytes(get("data")), dtype=np.uint8).reshape(h, int(get("step")))
    img = rows[:, : w * dtype.itemsize].copy().view(dtype).reshape(h, w).astype(np.float32)
    if enc == "16UC1":
        img *= 1e-3
    img[~np.isfinite(img) | (img <= 0)] = 0.0
    return img


def occupancy_grid(t: float, occ, load_time: float = 0.0) -> dict:
    """``nav_msgs/OccupancyGrid`` of an :class:`~activeslam.world.OccupancyMap`."""
    rows, cols = occ.data.shape
    ox, oy, oyaw = occ.origin
    return {
        "header": header(t, FRAMES["map"]),
        "info": {
            "map_load_time": stamp(load_time),
            "resolution": float(occ.resolution),
            "width": int(cols),
            "height": int(rows),
            "origin": _pose(ox, oy, oyaw),
        },
        "data": array.array("b", np.ascontiguousarray(occ.data, dtype=np.int8).tobytes()),
    }


def pose_with_covariance(t: float, pose: np.ndarray, cov3: np.ndarray) -> dict:
    """``geometry_msgs/PoseWithCovarianceStamped`` in ``map``."""
    return {"header": header(t, FRAMES["map"]),
            "pose": {"pose": _pose(*pose), "covariance": covariance6(cov3)}}  # fmt: skip


def twist(v: float, w: float) -> dict:
    """``geometry_msgs/Twist`` of a planar command."""
    return {"linear": {"x": float(v), "y": 0.0, "z": 0.0},
            "angular": {"x": 0.0, "y": 0.0, "z": float(w)}}  # fmt: skip


def action_uncertainty(variance: float, alarm: float, action: int, probs) -> dict:
    """``std_msgs/Float32MultiArray`` laid out as :data:`UNCERTAINTY_FIELDS`."""
    values = [float(variance), float(alarm), float(action), *map(float, probs)]
    n = len(UNCERTAINTY_FIELDS)
    if len(values) != n:
        raise ValueError(f"expected {n - 3} action probabilities, got {len(values) - 3}")
    dim = {"label": ",".join(UNCERTAINTY_FIELDS), "size": n, "stride": n}
    return {"layout": {"dim": [dim], "data_offset": 0}, "data": array.array("f", values)}


def sim_messages(frame, sim, t: float | None = None) -> dict[str, dict]:
    """The per-step topics of a :class:`~activeslam.ros.driver.SimFrame` by topic name,
    stamped ``t`` (default: the sim time ``frame.time``); ``sim`` is the SimConfig.
    ``/map`` and ``/tf_static`` are not per-step (:func:`occupancy_grid`,
    :func:`static_transforms`)."""
    t = frame.time if t is None else t
    odom = frame.odom
    mx, my, myaw = map_to_odom(frame.slam_pose, odom)
    out = {
        "/scan": laser_scan(t, frame.lidar, sim.lidar, sim.robot.dt),
        "/odom": odometry(t, odom, frame.odom_covariance, frame.velocity),
        "/tf": tf_message([
            transform(t, FRAMES["map"], FRAMES["odom"], (mx, my, 0.0), myaw),
            transform(t, FRAMES["odom"], FRAMES["base"], (odom[0], odom[1], 0.0), float(odom[2])),
        ]),
        "/pose_covariance": pose_with_covariance(t, frame.slam_pose, frame.slam_covariance),
    }  # fmt: skip
    if frame.depth is not None:
        out["/camera/depth/image_raw"] = depth_image(t, frame.depth)
    return out
