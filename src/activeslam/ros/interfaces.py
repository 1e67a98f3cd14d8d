"""rclpy message classes, dict -> message conversion and the topics' QoS.

Imported by the nodes only (it imports rclpy's message packages). ``tf2_msgs`` comes
from :func:`activeslam.ros.tf2_build.ensure_tf2_msgs` when no ROS installation has it.
"""

from __future__ import annotations

import importlib
from functools import cache

from activeslam.ros.topics import Topic

__all__ = ["message_class", "qos", "to_ros"]


@cache
def message_class(type_name: str):
    """The rclpy class of ``package/msg/Name`` (or ``package/Name``)."""
    package, _, name = type_name.replace("/msg/", "/").partition("/")
    if package == "tf2_msgs":
        from activeslam.ros.tf2_build import ensure_tf2_msgs

        return getattr(ensure_tf2_msgs(), name)
    return getattr(importlib.import_module(f"{package}.msg"), name)


def to_ros(type_or_class, values: dict):
    """An rclpy message of ``type_or_class`` (a type name or class) filled from ``values``
    (a dict of :mod:`activeslam.ros.messages`: nested dicts for nested messages, lists of
    dicts for message sequences)."""
    cls = message_class(type_or_class) if isinstance(type_or_class, str) else type_or_class
    return _fill(cls(), values)


def _fill(msg, values: dict):
    fields = msg.get_fields_and_field_types()
    for key, value in values.items():
        if isinstance(value, dict):
            _fill(getattr(msg, key), value)
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            element = message_class(fields[key].removeprefix("sequence<").rstrip(">"))
            setattr(msg, key, [_fill(element(), v) for v in value])
        else:
            setattr(msg, key, value)
    return msg


def qos(topic: Topic):
    """The QoS profile of ``topic``: ``reliable`` (keep last 10, volatile) or ``latched``
    (keep last 1, transient local: late subscribers get the last message, as map_server
    and robot_state_publisher do)."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    if topic.qos == "latched":
        return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)  # fmt: skip
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
