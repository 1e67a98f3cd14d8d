"""A native Gymnasium vector env: N robots stepped in one batched simulator call."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from activeslam.envs.config import EnvConfig, make_env_config
from activeslam.envs.core import Engine, EngineStep
from activeslam.envs.env import render_robot
from activeslam.envs.reward import reward_info_keys
from activeslam.envs.spaces import action_space, check_actions, observation_space
from activeslam.errors import ConfigError
from activeslam.policy.base import PolicyContext
from activeslam.world import World

__all__ = ["ActiveSLAMVectorEnv"]

_INFO_KEYS = (
    "reward_base",
    "reward_uncertainty",
    "d_opt",
    "coverage",
    "pose",
    "pose_estimate",
    "odometry",
    "distance",
    "pose_covariance",
    "keyframe",
    "loop_closure",
    "n_nonfinite",
    "episode_step",
)


class ActiveSLAMVectorEnv(VectorEnv):
    """``num_envs`` independent ``ActiveSLAM-v0`` robots in one world, stepped together.

    One :class:`~activeslam.sim.BatchSimulator` moves and senses all robots in one
    call; each robot has its own :class:`~activeslam.slam.ActiveSlam`. Spaces,
    reward, episode ends and info keys are those of
    :class:`~activeslam.envs.ActiveSLAMEnv` (info values are arrays over robots,
    each key with a ``_key`` mask as Gymnasium vector envs do), plus
    ``reward_<term>`` for each term of the reward preset beyond ``reward_base`` and
    ``reward_uncertainty`` (none for ``thesis``; ``exploration``: ``reward_cells``,
    ``reward_collision``, ``reward_loop_closure``).

    Seeding: ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list of seeds
    is taken as is), like :class:`gymnasium.vector.SyncVectorEnv`; sub-env ``i``
    then produces bit for bit the rollout of ``ActiveSLAMEnv`` reset with seed
    ``s + i`` and given the same actions (including its autoresets, below).

    Autoreset (``metadata["autoreset_mode"]`` = ``AutoresetMode.NEXT_STEP``, the
    Gymnasium 1.x default): after a step where sub-env ``i`` is terminated or
    truncated, the *next* ``step()`` ignores action ``i``, resets sub-env ``i`` and
    returns its reset observation with reward 0, ``terminated = truncated = False``
    and the reset's info. So the final observation of an episode is the one
    returned with ``terminated``/``truncated`` True.

    ``reset(options={"reset_mask": mask})`` resets only the masked sub-envs and
    ``options={"poses": (N, 3)}`` gives explicit start poses. :meth:`set_world` moves
    every robot to another world at the next (full) ``reset()``.

    Args:
        num_envs: number of robots.
        render_mode: ``None`` or ``"rgb_array"`` (``render()`` returns one frame per robot).
        config: an :class:`~activeslam.envs.EnvConfig`; keyword arguments override it.
    """

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 5,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 16,
        render_mode: str | None = None,
        config: EnvConfig | None = None,
        **kwargs: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        world = kwargs.pop("world", None)
        if isinstance(world, World):
            kwargs["world"] = world.name
        elif world is not None:
            kwargs["world"] = world
        self.config = make_env_config(config, kwargs, extra=("num_envs", "render_mode", "config"))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"render_mode={render_mode!r}; valid: {self.metadata['render_modes']} or None"
            )
        self.num_envs = num_envs
        self.render_mode = render_mode
        self._engine = Engine(
            self.config,
            num_envs,
            world=world if isinstance(world, World) else None,
            record_trajectory=render_mode is not None,
        )
        self.world = self._engine.world
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._obs_kind = self.config.obs
        self._term_keys = tuple(
            (key, key[len("reward_") :]) for key in reward_info_keys(self.config.reward.preset)
        )
        self._rngs: list[np.random.Generator] | None = None
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._mask = np.ones(num_envs, dtype=bool)
        self._mask.setflags(write=False)
        self._renderer = None
        self._next_world: World | None = None

    # ----------------------------------------------------------------- API
    def set_world(self, world: World) -> None:
        """Move every robot to ``world`` at the next ``reset()``, which must reset them all:
        the simulator, the SLAMs and the spawns are made anew for it (config unchanged)."""
        if not isinstance(world, World):
            raise ConfigError(f"set_world needs a World, got {type(world).__name__}")
        self._next_world = world

    def _switch_world(self, mask: np.ndarray) -> None:
        """Apply a pending :meth:`set_world` before a reset of the robots in ``mask``."""
        if not mask.all():
            raise ValueError("a reset after set_world() must reset every robot (no reset_mask)")
        world, self._next_world = self._next_world, None
        record = self._engine.record_trajectory
        self._engine = Engine(self.config, self.num_envs, world=world, record_trajectory=record)
        self.world = self._engine.world
        self._renderer = None

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"need {n} seeds, got {len(seeds)}")
        super().reset(seed=None if seed is None else seeds[0])
        if self._rngs is None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        else:
            for i, s in enumerate(seeds):
                if s is not None:
                    self._rngs[i] = seeding.np_random(s)[0]
        options = options or {}
        mask = np.asarray(options.get("reset_mask", np.ones(n, dtype=bool)), dtype=bool)
        if mask.shape != (n,):
            raise ValueError(f"options['reset_mask'] must have shape ({n},), got {mask.shape}")
        if self._next_world is not None:
            self._switch_world(mask)
        index = np.flatnonzero(mask)
        poses = options.get("poses")
        if poses is not None:
            poses = np.asarray(poses, dtype=np.float64).reshape(n, 3)[index]
        out = self._engine.reset(
            index, [self._rngs[i] for i in index], poses, reseeded=seed is not None
        )
        self._autoreset[index] = False
        return self._observations(out), self._infos(out)

    def step(self, actions):
        if self._rngs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        a = check_actions(actions, self.num_envs)
        eng = self._engine
        resetting = np.flatnonzero(self._autoreset)
        if resetting.size == 0:
            out = eng.step(a)
        else:
            # NEXT_STEP autoreset: the simulator moves every robot, then the finished
            # ones are reset (their step and SLAM update are discarded / skipped).
            out = eng.step(a, active=~self._autoreset)
            reset = eng.reset(resetting, [self._rngs[i] for i in resetting])
            _merge_rows(out, reset, resetting)
        self._autoreset = out.terminated | out.truncated
        return (
            self._observations(out),
            out.reward,
            out.terminated,
            out.truncated,
            self._infos(out),
        )

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; use render_mode='rgb_array'")
            return None
        return tuple(render_robot(self, self._engine, i) for i in range(self.num_envs))

    @property
    def slams(self):
        """The robots' :class:`~activeslam.slam.ActiveSlam` objects, for reading the SLAM's
        products (trajectory, keyframes, loop closures) after a run; policies get a
        :meth:`policy_context` instead."""
        return self._engine.slams

    @property
    def distance(self) -> np.ndarray:
        """(N,) path length each robot drove in its current episode [m]."""
        return self._engine.distance.copy()

    @property
    def slam_seconds(self) -> np.ndarray:
        """(N,) each robot's SLAM wall time since the env was made or its world set [s]."""
        return self._engine.slam_seconds.copy()

    def occupancy_map(self, i: int):
        """Robot ``i``'s current SLAM map (an :class:`~activeslam.world.OccupancyMap`)."""
        return self._engine.slams[i].occupancy_map()

    def policy_context(self, info: dict[str, Any], new_episode: np.ndarray) -> PolicyContext:
        """The read-only :class:`~activeslam.policy.PolicyContext` after a step with ``info``;
        ``new_episode`` marks the robots this step autoresets."""
        relocated = np.zeros(self.num_envs, dtype=bool)
        if self.config.on_collision == "respawn":
            relocated = np.asarray(info["collided"], dtype=bool)
        return PolicyContext(
            pose_estimate=np.asarray(info["pose_estimate"]),
            occupancy_map=self.occupancy_map,
            new_episode=np.asarray(new_episode, dtype=bool),
            relocated=relocated,
        )

    # ------------------------------------------------------------- helpers
    def _observations(self, out: EngineStep):
        kind = self._obs_kind
        if kind == "depth":
            return out.depth
        lidar = self._engine.lidar_observation(out.lidar)
        if kind == "lidar":
            return lidar
        return {"depth": out.depth, "lidar": lidar}

    def _infos(self, out: EngineStep) -> dict[str, Any]:
        m = self._mask
        info: dict[str, Any] = {"collided": out.collided, "_collided": m}
        for key in _INFO_KEYS:
            info[key] = getattr(out, key)
            info["_" + key] = m
        for key, term in self._term_keys:  # the preset's other terms (none for thesis)
            info[key] = out.reward_terms[term]
            info["_" + key] = m
        return info


def _merge_rows(out: EngineStep, reset: EngineStep, rows: np.ndarray) -> None:
    """Overwrite ``rows`` of a step with those of a reset (in place)."""
    for name in EngineStep.__dataclass_fields__:
        dst = getattr(out, name)
        if dst is None:
            continue
        src = getattr(reset, name)
        if isinstance(dst, dict):  # reward_terms
            for key in dst:
                dst[key] = _merged(dst[key], src[key], rows)
        else:
            setattr(out, name, _merged(dst, src, rows))


def _merged(dst: np.ndarray, src: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``dst`` with ``rows`` from ``src`` (in place unless ``dst`` is read-only)."""
    if dst.dtype != src.dtype:  # sanitised arrays keep the simulator's dtypes
        src = src.astype(dst.dtype)
    if not dst.flags.writeable:
        dst = dst.copy()
    dst[rows] = src[rows]
    return dst
