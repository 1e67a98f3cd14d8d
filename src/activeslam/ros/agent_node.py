"""``activeslam ros agent MODEL``: a trained actor as a ROS 2 node.

For each depth image on ``depth_topic`` (``sensor_msgs/Image``, ``32FC1`` metres or
``16UC1`` millimetres; subscribed best effort, so a camera's sensor-data QoS and the
simulator's reliable one both match) it decides with
:class:`~activeslam.ros.agent.DepthAgent` and publishes the action's velocity on
``/cmd_vel`` (``geometry_msgs/Twist``) and ``/action_uncertainty``
(``std_msgs/Float32MultiArray``, :data:`~activeslam.ros.topics.UNCERTAINTY_FIELDS`).

Parameters (``--ros-args -p name:=value``): ``model`` (str), ``depth_topic`` (str,
default ``/camera/depth/image_raw``), ``mode`` (str, ``greedy``), ``threshold`` (float,
NaN = no alarm). SIGINT / SIGTERM stop it; it then publishes a zero ``/cmd_vel``.
"""

from __future__ import annotations

import math
import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data

from activeslam.ros import messages
from activeslam.ros.agent import DepthAgent
from activeslam.ros.interfaces import message_class, qos, to_ros
from activeslam.ros.spin import spin_until_shutdown
from activeslam.ros.topics import AGENT_TOPICS

__all__ = ["AgentNode", "default_parameters", "main"]

DEPTH_TOPIC = "/camera/depth/image_raw"


class AgentNode(Node):
    """The agent node (see module docstring); ``defaults`` are the parameters'."""

    def __init__(self, defaults: dict):
        super().__init__("activeslam_agent")
        p = {k: self.declare_parameter(k, v).value for k, v in defaults.items()}
        self.params = p
        self.agent = DepthAgent(p["model"], p["mode"], p["threshold"])
        self.types = {t.name: t.type for t in AGENT_TOPICS}
        self.pubs = {t.name: self.create_publisher(message_class(t.type), t.name, qos(t))
                     for t in AGENT_TOPICS}  # fmt: skip
        self.frames = 0
        self.create_subscription(message_class("sensor_msgs/msg/Image"), p["depth_topic"],
                                 self._on_depth, qos_profile_sensor_data)  # fmt: skip
        alarm = (
            "no alarm" if self.agent.threshold is None else f"alarm over {self.agent.threshold:g}"
        )
        self.get_logger().info(f"{self.agent.kind} actor from {p['model']} on {p['depth_topic']}"
                               f" ({p['mode']}, {alarm})")  # fmt: skip

    def _on_depth(self, msg) -> None:
        try:
            depth = messages.depth_from_image(msg)
        except ValueError as exc:
            self.get_logger().error(str(exc), throttle_duration_sec=5.0)
            return
        d = self.agent.decide(depth)
        self.frames += 1
        self._publish("/cmd_vel", messages.twist(d.v, d.w))
        self._publish("/action_uncertainty",
                      messages.action_uncertainty(d.variance, d.alarm, d.action, d.probs))  # fmt: skip
        if d.alarm == 1.0:
            self.get_logger().warn(f"variance {d.variance:.3g} over {self.agent.threshold:g}",
                                   throttle_duration_sec=1.0)  # fmt: skip

    def _publish(self, topic: str, values: dict) -> None:
        self.pubs[topic].publish(to_ros(self.types[topic], values))

    def stop(self) -> None:
        """A zero command, so the robot does not keep the last action."""
        try:
            self._publish("/cmd_vel", messages.twist(0.0, 0.0))
        except Exception:  # noqa: BLE001 - the context may already be shut down
            pass


def default_parameters(model: str, depth_topic: str = DEPTH_TOPIC, mode: str = "greedy",
                       threshold: float | None = None) -> dict:  # fmt: skip
    return {"model": str(model), "depth_topic": str(depth_topic), "mode": str(mode),
            "threshold": math.nan if threshold is None else float(threshold)}  # fmt: skip


def main(defaults: dict, ros_args: list[str] | None = None) -> int:
    """Run the node until SIGINT / SIGTERM; ``ros_args`` follow ``--ros-args``."""
    from activeslam.ros.network import default_to_localhost

    default_to_localhost()
    rclpy.init(args=["activeslam-ros-agent", "--ros-args", *(ros_args or [])])
    node = None
    try:
        node = AgentNode(defaults)
        spin_until_shutdown(node)
    finally:
        if node is not None:
            node.stop()
            print(f"activeslam ros agent: {node.frames} frames", file=sys.stderr)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
