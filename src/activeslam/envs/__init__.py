"""Gymnasium environments of the thesis's active-SLAM task (``ActiveSLAM-v0``).

Importing this package registers ``ActiveSLAM-v0`` with Gymnasium and imports
nothing heavy: the env classes load on first use (PEP 562 ``__getattr__``).

- :class:`ActiveSLAMEnv`: one robot (``gymnasium.make("ActiveSLAM-v0")``);
- :class:`ActiveSLAMVectorEnv`: N robots in one batched simulator
  (``gymnasium.make_vec("ActiveSLAM-v0", num_envs=16)``), next-step autoreset;
- :class:`RewardConfig`, :func:`thesis_reward`: the reward, thesis eq 3.6;
- :class:`EnvConfig`: every option, typed;
- ``wrappers``: :class:`PerturbObservation` / :class:`VectorPerturbObservation` with
  the observation perturbations :class:`GaussianNoiseObservation`,
  :class:`PixelDropoutObservation`, :class:`SaltAndPepperObservation` and
  :class:`BlurObservation`, recording the perturbation for SNR;
- :class:`SB3VecEnv`, :func:`make_sb3_vec_env`: the vector env as a Stable-Baselines3
  ``VecEnv`` (same-step autoreset; needs ``stable-baselines3``, so not in ``__all__``).

See ``docs/envs.md``.
"""

from __future__ import annotations

import importlib
from typing import Any

from activeslam.envs.registration import ENV_ID, register_envs

_LAZY = {
    "ActiveSLAMEnv": "activeslam.envs.env",
    "ActiveSLAMVectorEnv": "activeslam.envs.vector_env",
    "EnvConfig": "activeslam.envs.config",
    "RewardConfig": "activeslam.envs.reward",
    "reward_terms": "activeslam.envs.reward",
    "thesis_reward": "activeslam.envs.reward",
    "BlurObservation": "activeslam.envs.wrappers",
    "GaussianNoiseObservation": "activeslam.envs.wrappers",
    "PixelDropoutObservation": "activeslam.envs.wrappers",
    "SaltAndPepperObservation": "activeslam.envs.wrappers",
    "PerturbObservation": "activeslam.envs.wrappers",
    "VectorPerturbObservation": "activeslam.envs.wrappers",
    "apply_blur": "activeslam.envs.wrappers",
    "apply_dropout": "activeslam.envs.wrappers",
    "apply_gaussian": "activeslam.envs.wrappers",
    "apply_salt_and_pepper": "activeslam.envs.wrappers",
    "snr_db": "activeslam.envs.wrappers",
}
# optional dependency (stable-baselines3): importable by name, left out of ``import *``
_OPTIONAL = {
    "SB3VecEnv": "activeslam.envs.sb3",
    "make_sb3_vec_env": "activeslam.envs.sb3",
}

__all__ = ["ENV_ID", "register_envs", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name) or _OPTIONAL.get(name)
    if module is None:
        raise AttributeError(f"module 'activeslam.envs' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*__all__, *_OPTIONAL])
