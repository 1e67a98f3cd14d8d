"""Stable-Baselines3 on the native vector env: :class:`SB3VecEnv`.

SB3's ``VecEnv`` API (``stable_baselines3.common.vec_env.base_vec_env``) differs from
Gymnasium's vector API in three ways this adapter converts:

- ``step`` returns ``(obs, rewards, dones, infos)``: ``dones = terminated | truncated``,
  ``infos`` a list of one dict per sub-env;
- **same-step autoreset**: when sub-env ``i`` is done, the returned ``obs[i]`` is already
  the next episode's first observation, the episode's last one is in
  ``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` is
  ``truncated and not terminated`` (what SB3's own ``DummyVecEnv`` reports);
- seeds and reset options are set beforehand (``seed()``, ``set_options()``) and used
  by the next ``reset()``.

The native :class:`~activeslam.envs.ActiveSLAMVectorEnv` autoresets on the *next* step
(``AutoresetMode.NEXT_STEP``), where it would ignore that step's action for the
finished robots. The adapter never lets that happen: right after a step in which
robots finished, it resets exactly those robots with
``reset(options={"reset_mask": done})`` (a partial reset without a seed, so each robot
keeps drawing from its own generator) and puts their reset observations into the
returned batch. Every action SB3 sends is therefore executed, and robot ``i``'s
sequence of episodes is the one the native env gives when driven with the same actions
(its autoreset steps left out), tested in ``tests/envs/test_sb3.py``. The partial reset
costs what the native autoreset costs (one ``Engine.reset`` of the finished robots).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs

__all__ = ["SB3VecEnv", "make_sb3_vec_env"]


class SB3VecEnv(VecEnv):
    """An SB3 ``VecEnv`` over a native Gymnasium vector env (see the module docstring).

    Args:
        env: a Gymnasium ``VectorEnv`` whose ``reset`` takes ``options["reset_mask"]``
            (:class:`~activeslam.envs.ActiveSLAMVectorEnv`, or wrappers that pass reset
            options on) and whose ``metadata["autoreset_mode"]`` is ``NEXT_STEP`` or
            ``DISABLED``: with either, a robot that is reset at once never autoresets.

    The sub-envs are rows of one env object: ``get_attr``/``set_attr``/``env_method``
    act on that object (once) and repeat its answer for every index asked for.
    """

    def __init__(self, env: gym.vector.VectorEnv):
        mode = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED):
            raise ValueError(f"SB3VecEnv needs a NEXT_STEP or DISABLED autoreset env, got {mode}")
        self.env = env
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> VecEnvObs:
        """Reset every robot with the seeds of ``seed()`` and the options of
        ``set_options()`` (used once, as in SB3's ``DummyVecEnv``)."""
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, info = self.env.reset(seed=seeds, options=self._shared_options())
        self.reset_infos = _split_info(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        """One native step; the finished robots are reset at once (same-step autoreset)."""
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, terminated, truncated, info = self.env.step(actions)
        dones = np.logical_or(terminated, truncated)
        infos = _split_info(info, self.num_envs)
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        if dones.any():
            obs = self._reset_finished(obs, dones, infos)
        return obs, np.asarray(rewards, dtype=np.float32), dones, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None):
        """False for every index: the robots are rows of one env, not wrapped ``gym.Env``s."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return list(self.env.render())

    # ------------------------------------------------------------------ helpers
    def _reset_finished(self, obs, dones: np.ndarray, infos: list[dict]) -> VecEnvObs:
        """Reset the robots in ``dones`` now; their last observation goes to
        ``terminal_observation`` and their reset observation into the returned batch."""
        rows = np.flatnonzero(dones)
        for i in rows:
            infos[i]["terminal_observation"] = _row(obs, i)
        new_obs, reset_info = self.env.reset(options={"reset_mask": dones})
        fresh = _split_info(reset_info, self.num_envs)
        for i in rows:
            self.reset_infos[i] = fresh[i]
        return _merge_rows(obs, new_obs, rows)

    def _shared_options(self) -> dict[str, Any] | None:
        """The native env takes one options dict for all robots: SB3's per-env options
        must therefore be equal (or empty)."""
        first = self._options[0]
        if any(o != first for o in self._options[1:]):
            raise ValueError("SB3VecEnv: set_options() must give every sub-env the same options")
        return dict(first) or None


def make_sb3_vec_env(num_envs: int = 16, **env_kwargs: Any) -> SB3VecEnv:
    """``SB3VecEnv(gymnasium.make_vec("ActiveSLAM-v0", num_envs, **env_kwargs))``: the
    native batched env (its ``vector_entry_point``) for SB3."""
    from activeslam.envs.registration import ENV_ID

    venv = gym.make_vec(
        ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs
    )
    return SB3VecEnv(venv)


# ---------------------------------------------------------------------- batch utilities
def _split_info(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """A Gymnasium vector info (arrays over robots, ``_key`` masks) as SB3's list of
    per-robot dicts, each holding the keys whose mask is set for that robot."""
    out: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get("_" + key)
        for i in range(n):
            if mask is None or mask[i]:
                out[i][key] = value[i]
    return out


def _row(obs: VecEnvObs, i: int):
    """A copy of robot ``i``'s observation (an array, or a dict of arrays)."""
    if isinstance(obs, dict):
        return {key: np.array(value[i]) for key, value in obs.items()}
    return np.array(obs[i])


def _merge_rows(obs: VecEnvObs, new: VecEnvObs, rows: np.ndarray) -> VecEnvObs:
    """``obs`` with ``rows`` taken from ``new`` (a new array; inputs unchanged)."""
    if isinstance(obs, dict):
        return {key: _merge_rows(obs[key], new[key], rows) for key in obs}
    merged = np.array(obs)
    merged[rows] = new[rows]
    return merged
