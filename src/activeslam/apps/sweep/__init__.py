"""``activeslam sweep SPEC``: methods x training seeds x protocols x worlds x levels, with
the trained network as the unit of every interval.

A spec (:mod:`~activeslam.apps.sweep.spec`) names the methods, training seeds and budget,
and the evaluation grid. The sweep (:func:`run_sweep`):

1. plans every network: a (method, seed) the package's zoo holds with the same training
   config is reused, any other is trained by the sweep (the existing trainer);
2. runs each unfinished network as one Ray Tune trial with 1 CPU
   (:mod:`~activeslam.apps.sweep.ray_runner`): train it if missing, then evaluate it
   through every protocol, world, mode, evaluation seed and noise
   (:mod:`~activeslam.apps.sweep.trial`). Locally Ray runs on this machine only; with an
   address, on an existing cluster;
3. writes the tables across networks (:mod:`~activeslam.apps.sweep.tables`) and the
   headline table (:mod:`~activeslam.apps.sweep.headline`).

Everything is resumable: killed and rerun, a sweep skips finished trainings, evaluation
runs and levels, and gives the same tables as an uninterrupted run.
"""

from activeslam.apps.sweep.plan import EvalRun, Network, plan_networks, plan_runs
from activeslam.apps.sweep.run import SweepOutcome, plan_sweep, run_sweep
from activeslam.apps.sweep.spec import EvalSpec, SweepSpec, TrainSpec, builtin_specs, load_spec

__all__ = [
    "EvalRun",
    "EvalSpec",
    "Network",
    "SweepOutcome",
    "SweepSpec",
    "TrainSpec",
    "builtin_specs",
    "load_spec",
    "plan_networks",
    "plan_runs",
    "plan_sweep",
    "run_sweep",
]
