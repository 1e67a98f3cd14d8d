"""One sweep trial: train a network if it is missing, then run its evaluations.

Every step is resumable from the files it leaves: a finished training run or evaluation
run is skipped, a killed training run resumes from its last checkpoint
(:func:`activeslam.agents.train`), and a killed evaluation resumes at the first level
it had not stored (:mod:`activeslam.apps.evaluation.level_cache`). So a trial may be
killed and started again any number of times, and a sweep killed midway resumes where it
stopped.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import torch

from activeslam.agents.config import TrainConfig
from activeslam.apps.sweep.plan import EvalRun, Network
from activeslam.rundir import RunLock

__all__ = ["ensure_trained", "run_network", "train_or_resume"]

Report = Callable[[dict], None]


def _finished(run_dir: Path, steps: int) -> bool:
    try:
        return json.loads((run_dir / "metrics.json").read_text()).get("steps", 0) >= steps
    except (OSError, ValueError):
        return False


def train_or_resume(cfg: TrainConfig, run_dir: Path) -> None:
    """Train ``cfg`` into ``run_dir``: resume it from its checkpoint (a finished run is left
    as it is; a larger budget extends it), or start anew if it has none (a run killed
    before its first checkpoint leaves files that are removed)."""
    from activeslam.agents import train

    resume = (run_dir / "checkpoint" / "meta.json").is_file()
    force = not resume and run_dir.is_dir() and any(run_dir.iterdir())
    with RunLock(run_dir, "train") as locked:
        train(cfg, locked, resume=resume, force=force)


def ensure_trained(network: Network) -> str:
    """The network's checkpoint dir, after training (or resuming) it if needed."""
    if network.train is None:
        return network.checkpoint
    run_dir = Path(network.checkpoint).parent
    if not _finished(run_dir, network.train.steps):
        train_or_resume(network.train, run_dir)
    return network.checkpoint


def run_network(network: Network, runs: list[EvalRun], out: Path,
                report: Report | None = None) -> dict:  # fmt: skip
    """Train ``network`` if needed, then evaluate it through ``runs`` (skipping finished
    ones); ``report`` gets a progress dict after each step."""
    from activeslam.apps.evaluation import evaluate

    torch.set_num_threads(1)
    report = report or (lambda _: None)
    checkpoint = ensure_trained(network)
    report({"network": network.name, "trained": 1, "runs_done": 0, "runs": len(runs)})
    for k, run in enumerate(runs, start=1):
        d = run.directory(out, network)
        if not (d / "metrics.json").is_file():
            with RunLock(d, "evaluate") as locked:
                evaluate(checkpoint, run.config, locked, levels_dir=run.levels_dir(out, network))
        report({"network": network.name, "trained": 1, "runs_done": k, "runs": len(runs)})
    return {"network": network.name, "runs": len(runs)}
