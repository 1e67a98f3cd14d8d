"""Checks activeslam.ros.cdr.encode against rclpy on every type the nodes publish: rclpy
reads the recorder's bytes back as the message the node publishes, and the recorder's
bytes equal rclpy's own serialization except in alignment padding (which rclpy leaves
uninitialised). Run as its own process by test_interfaces.py; prints JSON.

rclpy's serialization needs no rclpy.init; the process is still started only with
localhost-only discovery (checked first)."""

from __future__ import annotations

import json
import os
import sys

from activeslam.ros.network import require_localhost


def main() -> int:
    require_localhost(os.environ)
    from rclpy.serialization import deserialize_message, serialize_message

    from activeslam.ros import messages
    from activeslam.ros.cdr import encode
    from activeslam.ros.driver import SimDriver
    from activeslam.ros.interfaces import message_class, to_ros

    d = SimDriver("circuit2", seed=0)
    frame = d.step(0.1, 0.3)
    batch = {**messages.sim_messages(frame, d.config, 1234.5)}
    types = {"/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
             "/tf": "tf2_msgs/msg/TFMessage", "/pose_covariance":
             "geometry_msgs/msg/PoseWithCovarianceStamped",
             "/camera/depth/image_raw": "sensor_msgs/msg/Image"}  # fmt: skip
    cases = [(types[k], v) for k, v in batch.items()]
    cases += [("tf2_msgs/msg/TFMessage", messages.static_transforms(0.0, d.config)),
              ("nav_msgs/msg/OccupancyGrid", messages.occupancy_grid(2.0, d.slam.occupancy_map())),
              ("geometry_msgs/msg/Twist", messages.twist(0.05, -0.3)),
              ("std_msgs/msg/Float32MultiArray",
               messages.action_uncertainty(0.01, 1.0, 1, [0.2, 0.5, 0.3]))]  # fmt: skip
    bad, padding = [], {}
    for t, v in cases:
        msg, ours = to_ros(t, v), encode(t, v)
        theirs = serialize_message(msg)  # float32 fields are rounded on the wire only
        if deserialize_message(ours, message_class(t)) != deserialize_message(
            theirs, message_class(t)
        ):
            bad.append(t)
        differ = [i for i in range(len(ours)) if i >= len(theirs) or ours[i] != theirs[i]]
        padding[t] = len(theirs) == len(ours) and all(ours[i] == 0 for i in differ)
    json.dump({"checked": [t for t, _ in cases], "mismatched": bad,
               "same_but_padding": padding}, sys.stdout)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
