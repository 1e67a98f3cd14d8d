"""Spinning a node until SIGINT / SIGTERM, shared by the sim and agent nodes."""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException

__all__ = ["spin_until_shutdown"]


def spin_until_shutdown(node) -> None:
    """``rclpy.spin(node)`` until SIGINT / SIGTERM.

    rclpy's signal handler shuts the context down while a callback may be running; a
    publish in that callback then fails ("publisher's context is invalid"). Such a failure,
    raised once the context is no longer ``rclpy.ok()``, ends the spin as the signal does;
    any failure while the context is still up propagates. The shutdown's is printed as one
    line on stderr.
    """
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:
        if rclpy.ok():
            raise
        print(f"activeslam: at shutdown: {type(err).__name__}: {err}", file=sys.stderr)
