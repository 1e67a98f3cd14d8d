"""Trials on Ray Tune: one trial per item, one CPU each, on this machine or a cluster.

Ray is an optional dependency (``pip install 'activeslam[ray]'``). Locally, ``ray.init``
starts a private Ray instance on this machine only (no address, no dashboard, no usage
reporting); with ``address`` it joins an existing cluster, whose nodes must see ``out``
at the same path (a shared file system) and have activeslam installed.

A sweep's Tune state (``OUT/ray/sweep``) is scratch: its trials keep their results in
the sweep directory and skip what is finished, so each run starts Tune afresh
(:mod:`activeslam.apps.sweep.trial`). A search (``activeslam tune``) restores its
experiment instead, so the sampled configurations and the scheduler's decisions survive
a kill (:func:`fit`).
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from activeslam.errors import ActiveSLAMError, ConfigError

__all__ = ["SweepError", "fit", "run_trials"]


class SweepError(ActiveSLAMError):
    """A trial of a sweep failed (the message names it and its error)."""


def _import_ray():
    try:
        import ray
        from ray import tune
    except ImportError:
        raise ConfigError(
            "activeslam sweep needs Ray Tune: pip install 'activeslam[ray]'"
        ) from None
    return ray, tune


def _start(ray, cpus: int | None, address: str | None) -> bool:
    """Start (or join) Ray; True if this call started it."""
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    if address is not None:
        ray.init(address=address, logging_level=logging.WARNING)
    else:
        # "local": a new Ray on this machine, even if RAY_ADDRESS names a cluster
        ray.init(address="local", num_cpus=cpus, include_dashboard=False,
                 logging_level=logging.WARNING)  # fmt: skip
    return True


def _trial(config: dict[str, Any], fn: Callable, items: dict[str, Any]) -> None:
    from ray import tune

    fn(items[config["trial"]], tune.report)


def run_trials(fn: Callable[[Any, Callable[[dict], None]], Any], items: dict[str, Any],
               out: Path, *, cpus: int | None = None, address: str | None = None,
               verbose: int = 1) -> None:  # fmt: skip
    """Run ``fn(item, report)`` for every item of ``items`` (name -> item) as one Tune
    trial with 1 CPU; ``report(dict)`` shows progress in Tune's table. Raises
    :class:`SweepError` after all trials ended if any failed."""
    if not items:
        return
    _, tune = _import_ray()
    trainable = tune.with_parameters(_trial, fn=fn, items=items)
    fit(trainable, {"trial": tune.grid_search(list(items))}, out, "sweep", cpus=cpus,
        address=address, verbose=verbose, fresh=True,
        tune_config={"trial_name_creator": lambda t: t.config["trial"],
                     "trial_dirname_creator": lambda t: t.config["trial"]})  # fmt: skip


def fit(trainable, param_space: dict, out: Path, name: str, *, cpus: int | None = None,
        address: str | None = None, verbose: int = 1, fresh: bool = False,
        tune_config: dict | None = None):  # fmt: skip
    """Fit a Tune experiment ``name`` stored in ``out/ray/name`` (1 CPU per trial):
    restored from there if it exists and ``fresh`` is False, else started anew. Returns
    the result grid; raises :class:`SweepError` if a trial failed."""
    ray, tune = _import_ray()
    started = _start(ray, cpus, address)
    storage = (Path(out) / "ray").resolve()
    path = storage / name
    if fresh:
        shutil.rmtree(path, ignore_errors=True)
    trainable = tune.with_resources(trainable, {"cpu": 1})
    try:
        if not fresh and tune.Tuner.can_restore(str(path)):
            tuner = tune.Tuner.restore(str(path), trainable, resume_errored=True)
        else:
            tuner = tune.Tuner(
                trainable, param_space=param_space,
                tune_config=tune.TuneConfig(**(tune_config or {})),
                run_config=tune.RunConfig(name=name, storage_path=str(storage), verbose=verbose),
            )  # fmt: skip
        grid = tuner.fit()
    finally:
        if started:
            ray.shutdown()
    _raise_failures(grid)
    return grid


def _raise_failures(grid) -> None:
    failed = [(r.config.get("trial", "?"), r.error) for r in grid if r.error is not None]
    if failed:
        name, err = failed[0]
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        first = str(err).strip().splitlines()[-1] if str(err).strip() else type(err).__name__
        raise SweepError(f"trial {name} failed{more}: {first}; rerun the sweep to resume")
