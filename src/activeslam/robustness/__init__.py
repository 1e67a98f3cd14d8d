"""Robustness of the agents to perturbed observations (thesis section 4.3 and beyond).

- :mod:`perturbations`: Gaussian noise, FGSM (thesis eq 4.2), PGD, stealth PGD;
- :mod:`evaluate`: the evaluation protocol (:class:`EvalConfig`, :func:`evaluate`);
- :mod:`monitor`: the variance warning signal (:class:`UncertaintyMonitor`);
- :mod:`statistics`: summaries with confidence intervals, AUROC by ranks;
- :mod:`baselines`: random, forward-only and frontier reference policies.

See ``docs/robustness.md``.
"""

from activeslam.robustness.baselines import BASELINES, make_baseline
from activeslam.robustness.evaluate import EvalConfig, eval_seed, evaluate, level_label, run_level
from activeslam.robustness.monitor import UncertaintyMonitor
from activeslam.robustness.perturbations import (
    DEFAULT_LEVELS,
    FGSM,
    NOISES,
    PGD,
    GaussianNoise,
    NoPerturbation,
    StealthPGD,
    make_perturbation,
)
from activeslam.robustness.statistics import auroc, detection_at_false_alarm, mean_ci, summarize

__all__ = [
    "BASELINES",
    "DEFAULT_LEVELS",
    "FGSM",
    "NOISES",
    "PGD",
    "EvalConfig",
    "GaussianNoise",
    "NoPerturbation",
    "StealthPGD",
    "UncertaintyMonitor",
    "auroc",
    "detection_at_false_alarm",
    "eval_seed",
    "evaluate",
    "level_label",
    "make_baseline",
    "make_perturbation",
    "mean_ci",
    "run_level",
    "summarize",
]
