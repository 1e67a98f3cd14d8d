"""Register ``ActiveSLAM-v0`` with Gymnasium (cheap: imports only gymnasium).

Gymnasium 1.x has no plugin entry points, so registration happens on import:
``import activeslam.envs`` registers the id in any order, and ``import activeslam``
registers it when Gymnasium is already imported, which is what
``gymnasium.make("activeslam:ActiveSLAM-v0")`` does (see ``activeslam/__init__.py``,
where the id and its string entry points are defined once).

The spec's ``vector_entry_point`` is what ``gymnasium.make_vec`` (Gymnasium >= 1.0) uses
when no ``vectorization_mode`` is given: ``make_vec("ActiveSLAM-v0", num_envs=16,
**kwargs)`` is ``ActiveSLAMVectorEnv(num_envs=16, **kwargs)`` (tests/envs/test_make_vec.py).
"""

from __future__ import annotations

import gymnasium  # noqa: F401  (imported first, so the package's registration applies)

from activeslam import _ENV_ID as ENV_ID
from activeslam import _register_with_loaded_gymnasium

__all__ = ["ENV_ID", "register_envs"]


def register_envs() -> None:
    """Register ``ActiveSLAM-v0`` (single and vector entry points) once."""
    _register_with_loaded_gymnasium()


register_envs()
