"""``activeslam tune SPEC``: hyperparameter search of the Bayes objectives on Ray Tune.

For each objective of the spec (:mod:`~activeslam.apps.tuning.spec`), ``trials``
configurations are sampled from the search space; each trial trains in rungs of
``report_every`` steps up to ``max_steps`` and is scored after each rung by a greedy
evaluation (:mod:`~activeslam.apps.tuning.trial`); ASHA (Li et al. 2020, "A System for
Massively Parallel Hyperparameter Tuning") stops the trials clearly behind. The search
runs on the same Ray layer as ``activeslam sweep`` (one CPU per trial, local unless
``--address``) and resumes after a kill: Tune restores the experiment, each trial its
training run and its stored scores. Outputs: ``OUT/<objective>/trials.csv`` (every trial)
and ``best.yaml`` (the best fully trained configuration, as training overrides).
"""

from activeslam.apps.tuning.run import run_tune, trial_rows
from activeslam.apps.tuning.spec import TuneSpec, builtin_tune_specs, load_tune_spec

__all__ = ["TuneSpec", "builtin_tune_specs", "load_tune_spec", "run_tune", "trial_rows"]
