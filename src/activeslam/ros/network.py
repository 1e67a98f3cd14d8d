"""Keep ROS 2 discovery on this machine unless the user asks for more.

ROS 2 (DDS) discovers peers by multicast on the local network by default. The nodes of
``activeslam ros`` default to this host only: when neither variable below is set, they
set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (ROS 2 Iron and later) and
``ROS_LOCALHOST_ONLY=1`` (Humble and earlier) in their own environment before
``rclpy.init``. To talk to another machine (a robot), set
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (and leave ``ROS_LOCALHOST_ONLY`` unset) first.
The tests start nodes only with both variables at their localhost values
(:func:`require_localhost`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, MutableMapping

from activeslam.errors import ConfigError

__all__ = ["LOCALHOST_ENV", "default_to_localhost", "is_localhost", "localhost_env",
           "require_localhost"]  # fmt: skip

LOCALHOST_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_LOCALHOST_ONLY": "1"}
"""The two variables that keep discovery on this host, at those values."""


def is_localhost(env: Mapping[str, str] | None = None) -> bool:
    """Both variables are set to their localhost values in ``env`` (default: os.environ)."""
    env = os.environ if env is None else env
    return all(env.get(k) == v for k, v in LOCALHOST_ENV.items())


def localhost_env(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of ``base`` (default: os.environ) with both variables at localhost values."""
    return {**(os.environ if base is None else base), **LOCALHOST_ENV}


def default_to_localhost(env: MutableMapping[str, str] | None = None) -> bool:
    """Set both variables in ``env`` (default: os.environ) when neither is set; True if
    discovery is then localhost-only."""
    env = os.environ if env is None else env
    if not any(k in env for k in LOCALHOST_ENV):
        env.update(LOCALHOST_ENV)
    return is_localhost(env)


def require_localhost(env: Mapping[str, str]) -> None:
    """Refuse (``ConfigError``) an environment that would let a node discover off-host."""
    bad = {k: env.get(k) for k, v in LOCALHOST_ENV.items() if env.get(k) != v}
    if bad:
        want = " ".join(f"{k}={v}" for k, v in LOCALHOST_ENV.items())
        raise ConfigError(f"refusing to start a ROS node without {want} (got {bad})")
