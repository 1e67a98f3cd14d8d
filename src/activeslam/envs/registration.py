"""Register ``ActiveSLAM-v0`` with Gymnasium (cheap: imports only gymnasium).

Gymnasium 1.x has no plugin entry points, so registration happens on import:
``import activeslam.envs`` (or ``import activeslam``, whose ``__init__`` imports
this module) registers the id; ``gymnasium.make("activeslam:ActiveSLAM-v0")``
imports ``activeslam`` first and so needs no prior import.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "ActiveSLAM-v0"

__all__ = ["ENV_ID", "register_envs"]


def register_envs() -> None:
    """Register ``ActiveSLAM-v0`` (single and vector entry points) once."""
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="activeslam.envs.env:ActiveSLAMEnv",
        vector_entry_point="activeslam.envs.vector_env:ActiveSLAMVectorEnv",
    )


register_envs()
