"""The evaluation sweep: every level of one agent, calibration, statistics and files."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, replace
from multiprocessing import get_context
from pathlib import Path

import torch

from activeslam.apps.evaluation.config import EvalConfig, level_label
from activeslam.apps.evaluation.level import LevelRun, checkpoint_world, run_level
from activeslam.apps.evaluation.level_cache import LevelCache, level_key
from activeslam.apps.evaluation.live_monitor import (
    MonitorOption,
    calibration_config,
    check_agent_signal,
    live_monitor,
)
from activeslam.apps.evaluation.output import write_evaluation
from activeslam.apps.evaluation.summary import (
    assess_monitor,
    signal_aurocs,
    split_clean,
    summarize_level,
)
from activeslam.errors import ConfigError
from activeslam.policy import BASELINES
from activeslam.results import EvaluationResult, MonitorInfo
from activeslam.robustness import UncertaintyMonitor

__all__ = ["evaluate", "evaluate_runs"]

SNR_DEFINITION = (
    "per frame 10 log10(sum x^2 / sum n^2) of the perturbation added, averaged in dB over "
    "the frames an action was taken on (infinite SNR frames excluded)"
)

Job = tuple  # (checkpoint, EvalConfig, noise, level, threshold): run_level's arguments


def _run_job(job: Job) -> LevelRun:
    return run_level(*job)


def _level_name(job: Job) -> str:
    """Cache name of a level job: its label, prefixed by the mode when that is not greedy
    (an override sweep's greedy calibration level is stored as ``calibration_clean``)."""
    _, cfg, noise, level, _ = job
    label = level_label(noise, level)
    return label if cfg.mode == "greedy" else f"{cfg.mode}_{label}"


def _map_levels(jobs: list[Job], workers: int, cache: LevelCache | None, names=None,
                initializer: Callable[[], None] | None = None) -> list[LevelRun]:  # fmt: skip
    """Run the levels (in ``workers`` processes), in job order. With a ``cache``, a level
    stored under the same key is loaded instead, and each new one is stored as it ends; if
    a level fails, the others finish and are stored before the error is raised."""
    names = names or [_level_name(j) for j in jobs]
    keys = [level_key(*j) if cache else None for j in jobs]
    results: list[LevelRun | None] = [cache.load(n, k) if cache else None
                                      for n, k in zip(names, keys, strict=True)]  # fmt: skip
    todo = [i for i, r in enumerate(results) if r is None]

    def done(i: int, run: LevelRun) -> None:
        results[i] = run
        if cache:
            cache.store(names[i], keys[i], run)

    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            done(i, run_level(*jobs[i]))
        return results  # type: ignore[return-value]
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=get_context("spawn"),
                             initializer=initializer) as pool:  # fmt: skip
        futures = {pool.submit(_run_job, jobs[i]): i for i in todo}
        failure: BaseException | None = None
        for fut in as_completed(futures):
            try:
                done(futures[fut], fut.result())
            except Exception as exc:  # keep (and store) the other levels, then raise
                failure = failure or exc
        if failure is not None:
            raise failure
    return results  # type: ignore[return-value]


def _check_agent(checkpoint, workers: int) -> bool:
    """True for a baseline name; refuses what cannot be evaluated."""
    if isinstance(checkpoint, str) and checkpoint in BASELINES:
        return True
    if isinstance(checkpoint, torch.nn.Module):
        if workers > 1:
            raise ConfigError(
                "an in-memory actor cannot be sent to workers; pass its checkpoint dir"
            )
        return False
    if not (Path(checkpoint) / "meta.json").exists():
        raise ConfigError(f"--checkpoint {checkpoint}: no meta.json (expected a checkpoint dir "
                          f"or one of {list(BASELINES)})")  # fmt: skip
    return False


def _run_levels(checkpoint, cfg: EvalConfig, out, workers: int, initializer, levels_dir,
                live: MonitorOption | None = None):  # fmt: skip
    """(runs, calibration run or None, calibrated threshold or None, monitor, the live
    monitor's calibration run or None)."""
    is_baseline = _check_agent(checkpoint, workers)
    if live is not None:
        if is_baseline:
            raise ConfigError(f"--monitor: the {checkpoint} baseline records no uncertainty signal")
        check_agent_signal(checkpoint, live)
    levels = [] if is_baseline or cfg.noise == "none" else list(cfg.level_list)
    noise = "none" if is_baseline else cfg.noise
    monitor = UncertaintyMonitor(cfg.monitor_percentile)
    cache = None
    if levels_dir is None and out is not None:
        levels_dir = Path(out) / "levels"
    if levels_dir is not None and not isinstance(checkpoint, torch.nn.Module):
        cache = LevelCache(levels_dir)
    calib, threshold = None, None
    if cfg.mode == "override" and cfg.threshold is None and not is_baseline:
        job = (checkpoint, replace(cfg, mode="greedy"), "none", 0.0, None)
        calib = _map_levels([job], 1, cache, names=["calibration_clean"])[0]
        threshold = monitor.fit(split_clean(calib)[0]).threshold
    jobs = []
    if cfg.include_clean or not levels:
        jobs.append((checkpoint, cfg, "none", 0.0, threshold))
    jobs += [(checkpoint, cfg, noise, lv, threshold) for lv in levels]
    names = [_level_name(j) for j in jobs]
    if live is not None:  # the live monitor's calibration epochs: a level of their own
        jobs.append((checkpoint, calibration_config(cfg), "none", 0.0, threshold))
        names.append("monitor_clean" if cfg.mode == "greedy" else f"{cfg.mode}_monitor_clean")
    runs = _map_levels(jobs, workers, cache, names=names, initializer=initializer)
    live_calib = runs.pop() if live is not None else None
    return runs, calib, threshold, monitor, live_calib


def evaluate_runs(checkpoint, config: EvalConfig, out: str | Path | None = None, *,
                  workers: int = 1, worker_initializer: Callable[[], None] | None = None,
                  levels_dir: str | Path | None = None, monitor: MonitorOption | None = None,
                  ) -> tuple[EvaluationResult, list[LevelRun]]:  # fmt: skip
    """:func:`evaluate`, also returning each level's :class:`LevelRun` (per-frame arrays).

    ``levels_dir``: where finished levels are stored and reused (default ``out/levels``;
    several runs of one agent may share one, e.g. for their clean level). ``monitor``:
    also calibrate a live monitor on that signal and report its flag rate per level
    (:mod:`activeslam.apps.evaluation.live_monitor`; the result's ``live_monitor``)."""
    t0 = time.perf_counter()
    threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    try:
        runs, calib, threshold, variance_monitor, live_calib = _run_levels(
            checkpoint, config, out, workers, worker_initializer, levels_dir, monitor
        )
    finally:
        torch.set_num_threads(threads)
    result = _result(checkpoint, config, runs, calib, threshold, variance_monitor)
    if monitor is not None:
        result = replace(result, live_monitor=live_monitor(monitor, config, live_calib, runs))
    result = replace(result, wall_seconds=time.perf_counter() - t0)
    if out is not None:
        write_evaluation(Path(out), result, runs)
    return result, runs


def evaluate(checkpoint, config: EvalConfig, out: str | Path | None = None, *,
             workers: int = 1, worker_initializer: Callable[[], None] | None = None,
             levels_dir: str | Path | None = None,
             record: str | Path | None = None,
             monitor: MonitorOption | None = None) -> EvaluationResult:  # fmt: skip
    """Run the sweep; with ``out``, write ``metrics.json``, ``epochs.csv``/``.json`` and arrays.

    ``checkpoint``: a training checkpoint dir, an :class:`~activeslam.agents.Actor`
    (``workers=1`` only), or a baseline name (``random``, ``forward``, ``frontier``:
    evaluated clean only). ``worker_initializer`` runs first in each worker process.
    ``levels_dir``: see :func:`evaluate_runs`. ``record``: also write epoch 0 of the clean
    level as ROS 2 topics to this MCAP file (:mod:`activeslam.apps.evaluation.record`).
    ``monitor``: see :func:`evaluate_runs`.
    """
    if record is not None:
        from activeslam.apps.evaluation.record import record_epoch

        record_epoch(checkpoint, config, record)
    return evaluate_runs(checkpoint, config, out, workers=workers,
                         worker_initializer=worker_initializer, levels_dir=levels_dir,
                         monitor=monitor)[0]  # fmt: skip


def _result(checkpoint, cfg: EvalConfig, runs, calib, threshold, monitor) -> EvaluationResult:
    kind = runs[0].kind
    clean = calib or next((r for r in runs if r.noise == "none"), None)
    summaries = [summarize_level(r, cfg.seed) for r in runs]
    if clean is not None and kind in ("bayes", "det"):
        summaries = [replace(s, signal_auroc=signal_aurocs(clean, r))
                     for s, r in zip(summaries, runs, strict=True)]  # fmt: skip
    info = None
    if kind == "bayes" and clean is not None:
        if not monitor.fitted:
            monitor.fit(split_clean(clean)[0])
        info = MonitorInfo(cfg.monitor_percentile, monitor.threshold,
                           calibrated_on=clean.label + " (even epochs)",
                           held_out=clean.label + " (odd epochs)")  # fmt: skip
        summaries = [_with_monitor(s, assess_monitor(monitor, clean, r))
                     for s, r in zip(summaries, runs, strict=True)]  # fmt: skip
    is_module = isinstance(checkpoint, torch.nn.Module)
    return EvaluationResult(
        agent=kind if kind != "baseline" else str(checkpoint),
        agent_kind=kind,
        checkpoint=None if is_module else str(checkpoint),
        world=cfg.world or checkpoint_world(checkpoint),
        noise="none" if kind == "baseline" else cfg.noise,
        seed=cfg.seed,
        protocol=cfg.protocol,
        config=asdict(cfg),
        override_threshold=threshold if threshold is not None else cfg.threshold,
        snr_definition=SNR_DEFINITION,
        monitor=info,
        levels=summaries,
        wall_seconds=0.0,
    )


def _with_monitor(summary, assessment):
    return replace(summary, monitor=assessment,
                   signal_auroc={"variance": assessment.auroc, **summary.signal_auroc})  # fmt: skip
