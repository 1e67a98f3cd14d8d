"""activeslam: uncertainty-aware deep reinforcement learning for active SLAM.

Pipeline (one sub-package per stage): ``world`` -> ``sim`` -> ``slam`` -> ``envs``
-> ``agents`` -> ``robustness`` -> ``report``; ``vdp`` (variational density
propagation layers) feeds ``agents``. See ``docs/architecture.md``.
"""

import activeslam.envs.registration  # noqa: F401  (registers ActiveSLAM-v0 with Gymnasium)
from activeslam.errors import ActiveSLAMError, CheckpointError, ConfigError, WorldError

__version__ = "0.1.0"

__all__ = ["ActiveSLAMError", "CheckpointError", "ConfigError", "WorldError", "__version__"]
