"""A test subscriber, run as its own process by tests/ros/conftest.py.

Subscribes to every documented topic of the sim and agent nodes, waits for the first
``/cmd_vel`` (the agent is up), then records arrival times for ``--window`` seconds.
Prints one JSON object: per topic the arrival times (monotonic seconds) and message
counts, ``/odom`` positions (all of them), the frames seen on ``/tf`` and
``/tf_static``, and the last ``/action_uncertainty`` values.

Refuses to run unless ROS discovery is localhost-only (checked before rclpy.init).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from activeslam.ros.network import require_localhost


def main() -> int:
    import os

    require_localhost(os.environ)
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=float, default=6.0)
    ap.add_argument("--deadline", type=float, default=40.0)
    args = ap.parse_args()

    import rclpy
    from rclpy.qos import qos_profile_sensor_data

    from activeslam.ros.interfaces import message_class, qos
    from activeslam.ros.topics import AGENT_TOPICS, SIM_TOPICS

    rclpy.init()
    node = rclpy.create_node("activeslam_test_probe")
    arrivals: dict[str, list[float]] = {t.name: [] for t in (*SIM_TOPICS, *AGENT_TOPICS)}
    odom: list[list[float]] = []
    frames: set[tuple[str, str]] = set()
    last: dict[str, object] = {}

    def callback(name):
        def on(msg):
            arrivals[name].append(time.monotonic())
            if name == "/odom":
                p = msg.pose.pose.position
                odom.append([time.monotonic(), p.x, p.y])
            elif name in ("/tf", "/tf_static"):
                frames.update((t.header.frame_id, t.child_frame_id) for t in msg.transforms)
            elif name == "/action_uncertainty":
                last[name] = {"data": [float(v) for v in msg.data],
                              "label": msg.layout.dim[0].label}  # fmt: skip
            elif name == "/camera/depth/image_raw":
                last[name] = {"encoding": msg.encoding, "shape": [msg.height, msg.width],
                              "frame": msg.header.frame_id}  # fmt: skip

        return on

    for t in (*SIM_TOPICS, *AGENT_TOPICS):
        profile = qos(t) if t.qos == "latched" else qos_profile_sensor_data
        node.create_subscription(message_class(t.type), t.name, callback(t.name), profile)
    start = time.monotonic()
    window_start = None
    while time.monotonic() - start < args.deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if window_start is None and arrivals["/cmd_vel"]:
            window_start = time.monotonic()
        if window_start is not None and time.monotonic() - window_start >= args.window:
            break
    out = {
        "start": start,
        "window_start": window_start,
        "window_end": time.monotonic(),
        "arrivals": arrivals,
        "odom": odom,
        "frames": sorted(frames),
        "last": last,
    }
    node.destroy_node()
    rclpy.try_shutdown()
    json.dump(out, sys.stdout)
    return 0


if __name__ == "__main__":
    sys.exit(main())
