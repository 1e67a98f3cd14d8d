"""The one interface every action-picking part implements: :class:`Policy`.

A policy maps a batch of observations (and, optionally, a read-only
:class:`PolicyContext` holding what a classical planner needs: the SLAM pose
estimate and map) to a typed :class:`ActionChoice`. The learned actors
(:class:`activeslam.agents.ActorPolicy`), the reference policies here
(:class:`RandomPolicy`, :class:`ForwardPolicy`, :class:`FrontierPolicy`) and the
robustness study's :class:`activeslam.robustness.PerturbedPolicy` all implement
it, and :class:`activeslam.rollout.Rollout` runs any of them.
"""

from activeslam.policy.base import (
    ACTING_MODES,
    OVERRIDE_THRESHOLD,
    SIGMA_MODES,
    ActionChoice,
    Policy,
    PolicyContext,
    fixed_choice,
)
from activeslam.policy.baselines import (
    BASELINES,
    ForwardPolicy,
    FrontierPolicy,
    RandomPolicy,
    make_baseline,
)

__all__ = [
    "ACTING_MODES",
    "BASELINES",
    "OVERRIDE_THRESHOLD",
    "SIGMA_MODES",
    "ActionChoice",
    "ForwardPolicy",
    "FrontierPolicy",
    "Policy",
    "PolicyContext",
    "RandomPolicy",
    "fixed_choice",
    "make_baseline",
]
