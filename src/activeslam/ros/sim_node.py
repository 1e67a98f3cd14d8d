"""``activeslam ros sim``: the simulated robot and its SLAM as a ROS 2 node.

A timer steps :class:`~activeslam.ros.driver.SimDriver` ``rate`` times a second (default
5 Hz = 1 / dt: real time) with the latest ``/cmd_vel`` (``geometry_msgs/Twist``: linear.x
[m/s], angular.z [rad/s], clipped to the robot's limits; zero when none arrived within
``cmd_timeout`` seconds) and publishes each step's :data:`~activeslam.ros.topics.SIM_TOPICS`
stamped with the node's clock; ``/map`` at ``map_rate``; ``/tf_static`` once (latched).
With ``record`` it writes the same messages to an MCAP file, each step's before it
publishes them (so at shutdown the recording may hold one last step that was not fully
published).

Parameters (``--ros-args -p name:=value``; the command's flags give the defaults):
``world`` (str), ``seed`` (int), ``rate`` (float, steps/s), ``map_rate`` (float, Hz),
``cmd_timeout`` (float, s), ``record`` (str, ``''`` = none). SIGINT / SIGTERM stop it
cleanly (the recording is finished; a publish that fails at shutdown leaves no partial
step in it).
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node

from activeslam.errors import ConfigError
from activeslam.ros import messages
from activeslam.ros.driver import SimDriver
from activeslam.ros.interfaces import message_class, qos, to_ros
from activeslam.ros.spin import spin_until_shutdown
from activeslam.ros.topics import MAP_RATE, SIM_RATE, SIM_TOPICS

__all__ = ["SimNode", "default_parameters", "main"]

_BY_NAME = {t.name: t for t in SIM_TOPICS}


class SimNode(Node):
    """The simulator node (see module docstring); ``defaults`` are the parameters'."""

    def __init__(self, defaults: dict):
        super().__init__("activeslam_sim")
        p = {k: self.declare_parameter(k, v).value for k, v in defaults.items()}
        if p["rate"] <= 0 or p["map_rate"] <= 0:
            raise ConfigError(f"rate and map_rate must be > 0, got {p['rate']}, {p['map_rate']}")
        self.params = p
        self.driver = SimDriver(p["world"], int(p["seed"]))
        self.map_every = max(1, round(p["rate"] / p["map_rate"]))
        self.pubs = {t.name: self.create_publisher(message_class(t.type), t.name, qos(t))
                     for t in SIM_TOPICS}  # fmt: skip
        self.recorder = None
        if p["record"]:
            from activeslam.ros.record import McapRecorder

            self.recorder = McapRecorder(p["record"], metadata={
                "source": "activeslam ros sim", "world": p["world"], "seed": p["seed"],
                "rate": p["rate"]})  # fmt: skip
        self._cmd = (0.0, 0.0)
        self._cmd_time = -np.inf
        twist = message_class("geometry_msgs/msg/Twist")
        self.create_subscription(twist, "/cmd_vel", self._on_cmd, 10)
        t = self._now()
        self._publish({"/tf_static": messages.static_transforms(t, self.driver.config)}, t)
        self._publish_step(self.driver.frame)
        self.timer = self.create_timer(1.0 / p["rate"], self._tick)
        self.get_logger().info(
            f"world {p['world']!r}, {p['rate']:g} steps/s (dt {self.driver.dt:g} s), "
            f"/map every {self.map_every} steps" + (f", recording {p['record']}" if p["record"] else "")
        )  # fmt: skip

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_cmd(self, msg) -> None:
        self._cmd = (float(msg.linear.x), float(msg.angular.z))
        self._cmd_time = time.monotonic()

    def _tick(self) -> None:
        fresh = time.monotonic() - self._cmd_time <= self.params["cmd_timeout"]
        v, w = self._cmd if fresh else (0.0, 0.0)
        self._publish_step(self.driver.step(v, w))

    def _publish_step(self, frame) -> None:
        t = self._now()
        step = messages.sim_messages(frame, self.driver.config, t)
        if frame.step % self.map_every == 0:
            step["/map"] = messages.occupancy_grid(t, self.driver.slam.occupancy_map())
        self._publish(step, t)

    def _publish(self, step: dict[str, dict], t: float) -> None:
        """Record ``step`` (topic -> values), then publish it. A shutdown can fail a publish
        midway (activeslam.ros.spin); recording first keeps that from cutting a step short."""
        if self.recorder is not None:
            self.recorder.write_all(step, t)
        for topic, values in step.items():
            self.pubs[topic].publish(to_ros(_BY_NAME[topic].type, values))

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()
            n = sum(self.recorder.counts.values())
            print(f"activeslam ros sim: wrote {self.recorder.path} ({n} messages)", file=sys.stderr)


def default_parameters(world: str = "circuit2", seed: int = 0, rate: float = SIM_RATE,
                       record: str = "") -> dict:  # fmt: skip
    return {"world": str(world), "seed": int(seed), "rate": float(rate),
            "map_rate": float(MAP_RATE), "cmd_timeout": 1.0, "record": str(record or "")}  # fmt: skip


def main(defaults: dict, ros_args: list[str] | None = None) -> int:
    """Run the node until SIGINT / SIGTERM; ``ros_args`` follow ``--ros-args``."""
    from activeslam.ros.network import default_to_localhost

    default_to_localhost()
    rclpy.init(args=["activeslam-ros-sim", "--ros-args", *(ros_args or [])])
    node = None
    try:
        node = SimNode(defaults)
        spin_until_shutdown(node)
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
