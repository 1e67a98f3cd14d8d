"""Typed configuration of the ActiveSLAM environments (one dataclass, every field documented)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from activeslam.config import from_dict
from activeslam.envs.reward import RewardConfig
from activeslam.errors import ConfigError
from activeslam.sim import SimConfig
from activeslam.slam import SlamConfig

__all__ = ["EnvConfig", "make_env_config"]

THESIS_EPOCH_STEPS = 1500
"""Steps per thesis epoch (200 epochs x 1500 steps; docs/design.md, "Thesis text versus code")."""


@dataclass(frozen=True)
class EnvConfig:
    """Configuration of :class:`ActiveSLAMEnv` / :class:`ActiveSLAMVectorEnv`.

    Every field is also a keyword argument of ``gymnasium.make("ActiveSLAM-v0", ...)``.
    """

    world: str = "circuit2"
    """World spec for :func:`activeslam.world.load_world` (built-in name, ROS map
    ``.yaml``, Gazebo ``.world``/``.sdf``, ``procedural:SEED``). The env keyword also
    accepts a :class:`~activeslam.world.World` instance."""
    obs: Literal["depth", "lidar", "dict"] = "depth"
    """Observation: ``depth`` (thesis: (1, 32, 32) z-depth [m]), ``lidar`` ((360,)
    ranges [m], no return -> range_max) or ``dict`` of both."""
    spawn: Literal["fixed", "random", "cycle"] = "fixed"
    """Start pose of an episode: ``fixed`` (``world.spawns[spawn_index]``, the thesis),
    ``random`` (a free cell at least ``spawn_clearance`` from obstacles, uniform yaw)
    or ``cycle`` (``world.spawns`` in turn, one per episode)."""
    spawn_index: int = 0
    """Which of ``world.spawns`` the ``fixed`` mode uses (thesis: 0)."""
    spawn_clearance: float = 0.4
    """Smallest obstacle distance of a ``random`` spawn [m] (> the 0.21 m collision range)."""
    on_collision: Literal["terminate", "respawn"] = "terminate"
    """What a collision does: ``terminate`` ends the episode (Gymnasium's
    ``terminated``; the thesis's robot reset is the next ``reset()``), ``respawn`` puts
    the robot back at a spawn (as ``spawn`` draws it) in the same episode and SLAM map
    (:meth:`ActiveSlam.relocate`), for exploration runs that keep their map."""
    max_episode_steps: int = THESIS_EPOCH_STEPS
    """Steps before ``truncated`` (thesis epoch: 1500)."""
    coverage_interval: int = 1
    """Recompute the SLAM map coverage every this many keyframes (0: never; info
    ``coverage`` then stays at its reset value)."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """The reward preset and its constants (default ``thesis``, eq 3.6). Also takes a
    preset name, ``reward="exploration"`` being ``RewardConfig(preset="exploration")``,
    or a mapping of fields; see :data:`~activeslam.envs.reward.REWARD_PRESETS`."""
    slam: SlamConfig = field(default_factory=SlamConfig)
    """SLAM back end (keyframes, ICP, loop closure, D-opt criterion)."""
    sim: SimConfig = field(default_factory=SimConfig)
    """Robot, odometry, LiDAR and depth camera."""

    def __post_init__(self) -> None:
        if isinstance(self.reward, str | Mapping):  # a preset name or a mapping of fields
            object.__setattr__(self, "reward", _reward_config(self.reward))
        if not isinstance(self.reward, RewardConfig):
            raise ConfigError(
                f"reward must be a RewardConfig, a preset name or a mapping, got {self.reward!r}"
            )
        if self.max_episode_steps < 1:
            raise ConfigError(f"max_episode_steps must be >= 1, got {self.max_episode_steps}")
        if self.coverage_interval < 0:
            raise ConfigError(f"coverage_interval must be >= 0, got {self.coverage_interval}")
        if self.spawn_clearance < 0:
            raise ConfigError(f"spawn_clearance must be >= 0, got {self.spawn_clearance}")
        if self.obs in ("depth", "dict") and not self.sim.render_depth:
            raise ConfigError(f"obs={self.obs!r} needs the depth camera: sim.render_depth=True")


def _reward_config(value: str | Mapping[str, Any]) -> RewardConfig:
    """``reward="exploration"`` -> ``RewardConfig(preset="exploration")``; a mapping is checked."""
    if isinstance(value, str):
        return RewardConfig(preset=value)
    return from_dict(RewardConfig, value, where="reward")


ENV_KEYWORDS = tuple(f.name for f in dataclasses.fields(EnvConfig))


def make_env_config(config: EnvConfig | None, overrides: dict[str, Any], *, extra=()) -> EnvConfig:
    """``config`` (default :class:`EnvConfig`) with keyword ``overrides`` applied, checked.

    A nested override replaces the whole sub-config (``reward={"eta": 0.02}`` is
    ``RewardConfig(eta=0.02)``); ``reward`` also takes a preset name
    (``reward="exploration"`` is ``RewardConfig(preset="exploration")``). An unknown
    keyword raises :class:`ConfigError` naming the valid ones (``extra`` names the
    caller's own keywords for that message).
    """
    base = EnvConfig() if config is None else config
    if not isinstance(base, EnvConfig):
        raise ConfigError(f"config must be an EnvConfig, got {type(base).__name__}")
    unknown = sorted(set(overrides) - set(ENV_KEYWORDS))
    if unknown:
        valid = sorted({*ENV_KEYWORDS, *extra})
        raise ConfigError(
            f"unknown keyword argument(s) {unknown} for ActiveSLAM-v0; valid: {valid}"
        )
    data = {name: getattr(base, name) for name in ENV_KEYWORDS}
    data.update(overrides)
    if isinstance(data["reward"], str):
        data["reward"] = _reward_config(data["reward"])
    return from_dict(EnvConfig, data, where="ActiveSLAM-v0")
