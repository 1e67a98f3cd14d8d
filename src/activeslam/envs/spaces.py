"""Observation and action spaces of the ActiveSLAM environments, and action checking."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from activeslam.envs.config import EnvConfig
from activeslam.sim import THESIS_ACTIONS

__all__ = ["observation_space", "action_space", "check_action", "check_actions"]

N_ACTIONS = len(THESIS_ACTIONS)
_ACTION_HELP = ", ".join(
    f"{i} {name} (v={v} m/s, w={w} rad/s)"
    for i, (name, (v, w)) in enumerate(
        zip(THESIS_ACTIONS.names, THESIS_ACTIONS.commands, strict=True)
    )
)


def observation_space(config: EnvConfig) -> spaces.Space:
    """The single-robot observation space for ``config.obs``."""
    cam, lid = config.sim.camera, config.sim.lidar
    depth = spaces.Box(0.0, float(cam.far), (1, cam.height, cam.width), np.float32)
    lidar = spaces.Box(0.0, float(lid.range_max), (lid.n_beams,), np.float32)
    if config.obs == "depth":
        return depth
    if config.obs == "lidar":
        return lidar
    return spaces.Dict({"depth": depth, "lidar": lidar})


def action_space() -> spaces.Discrete:
    """``Discrete(3)``: the thesis's forward, left, right."""
    return spaces.Discrete(N_ACTIONS)


def check_action(action) -> int:
    """One action as an int, or a ValueError naming the valid actions."""
    if isinstance(action, np.ndarray) and action.size == 1:
        action = action.reshape(()).item() if action.dtype.kind in "iu" else action
    if isinstance(action, bool | np.bool_) or not isinstance(action, int | np.integer):
        raise ValueError(f"invalid action {action!r}: expected an integer, one of {_ACTION_HELP}")
    if not 0 <= action < N_ACTIONS:
        raise ValueError(f"invalid action {action!r}: expected one of {_ACTION_HELP}")
    return int(action)


def check_actions(actions, n: int) -> np.ndarray:
    """A batch of ``n`` actions as an int64 array, or a ValueError naming the valid actions."""
    a = np.asarray(actions)
    if a.shape != (n,):
        raise ValueError(f"invalid actions: expected shape ({n},), got {a.shape}")
    if a.dtype.kind not in "iu":
        raise ValueError(f"invalid actions {a!r}: expected integers, each one of {_ACTION_HELP}")
    if a.min() < 0 or a.max() >= N_ACTIONS:
        raise ValueError(f"invalid actions {a.tolist()}: each must be one of {_ACTION_HELP}")
    return a.astype(np.int64, copy=False)
