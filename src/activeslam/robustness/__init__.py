"""Robustness of the agents to perturbed observations (thesis section 4.3 and beyond).

- :mod:`perturbations`: Gaussian noise, salt-and-pepper, blur, FGSM (thesis eq 4.2), PGD,
  stealth PGD (against a chosen detector signal), smooth PGD;
- :mod:`perturbed_policy`: :class:`PerturbedPolicy`, an agent that sees perturbed frames;
- :mod:`monitor`: the warning signal, a threshold on any named per-frame signal,
  calibrated to a false-alarm rate on clean frames (:class:`UncertaintyMonitor`);
- :mod:`statistics`: summaries with confidence intervals, AUROC by ranks.

The evaluation protocol that runs them is :mod:`activeslam.apps.evaluation`
(``activeslam evaluate``). See ``docs/robustness.md``.
"""

from activeslam.agents.noise_estimate import immerkaer_sigma
from activeslam.robustness.monitor import UncertaintyMonitor
from activeslam.robustness.perturbations import (
    DEFAULT_LEVELS,
    FGSM,
    NOISES,
    PGD,
    STEALTH_SIGNALS,
    Blur,
    GaussianNoise,
    NoPerturbation,
    SaltPepper,
    SmoothPGD,
    StealthPGD,
    gaussian_blur,
    make_perturbation,
)
from activeslam.robustness.perturbed_policy import PerturbedPolicy
from activeslam.robustness.statistics import auroc, detection_at_false_alarm, mean_ci, summarize

__all__ = [
    "DEFAULT_LEVELS",
    "FGSM",
    "NOISES",
    "PGD",
    "STEALTH_SIGNALS",
    "Blur",
    "GaussianNoise",
    "NoPerturbation",
    "PerturbedPolicy",
    "SaltPepper",
    "SmoothPGD",
    "StealthPGD",
    "UncertaintyMonitor",
    "auroc",
    "detection_at_false_alarm",
    "gaussian_blur",
    "immerkaer_sigma",
    "make_perturbation",
    "mean_ci",
    "summarize",
]
