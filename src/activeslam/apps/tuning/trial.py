"""One search trial: train a sampled configuration in rungs, scoring each rung greedily.

The trial trains into ``OUT/<objective>/trials/<trial id>/train`` up to each budget of
:attr:`TuneSpec.budgets` (the trainer extends a run by resuming it with a larger budget),
evaluates the checkpoint greedily on the clean level (``evaluate``), stores the score in
``evals.json`` and reports ``{eval_return, steps}`` to the scheduler, which may stop it.
A restored trial reports its stored scores again and goes on from its last checkpoint.
A search started afresh over kept records (its Ray state lost, or records copied back)
samples the same configurations in the same order (the sampler is seeded), so a trial
adopts the record of the same sample index and configuration (:func:`trial_dir`) instead
of training it again.

A configuration whose training diverges (a NaN or infinite loss or weight, or a
covariance no jitter makes positive definite) is a result, not a crash: the trial writes
``diverged.json`` (the step its log reached and the error), reports no further score and
ends; the tables list it as diverged.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import torch

from activeslam.agents.config import TrainConfig
from activeslam.agents.logger import read_rows
from activeslam.agents.trainer import TrainingDivergedError
from activeslam.apps.sweep.plan import train_config
from activeslam.apps.sweep.trial import train_or_resume
from activeslam.apps.tuning.spec import TuneSpec

__all__ = ["SearchSetup", "nested", "run_trial", "search_trial", "trial_config", "trial_dir"]


@dataclass(frozen=True)
class SearchSetup:
    spec: TuneSpec
    out: Path
    initializer: Callable[[], None] | None = None


def nested(flat: dict[str, Any]) -> dict[str, Any]:
    """``{"a2c.kl_weight": x}`` -> ``{"a2c": {"kl_weight": x}}``."""
    out: dict[str, Any] = {}
    for path, value in flat.items():
        *sections, key = path.split(".")
        node = out
        for s in sections:
            node = node.setdefault(s, {})
        node[key] = value
    return out


def trial_config(spec: TuneSpec, config: dict[str, Any]) -> TrainConfig:
    """The training config of a sampled ``config`` (``objective`` plus dotted paths)."""
    params = {k: v for k, v in config.items() if k != "objective"}
    extra = nested({**params, "a2c.objective": config["objective"]})
    return train_config(spec.train, "bayes", spec.seed, spec.max_steps, extra)


def _sample_index(trial_id: str) -> str:
    """Tune's trial ids are ``<experiment>_<sample index>``, e.g. ``66aa2_00007``."""
    return trial_id.rpartition("_")[2]


def _params(d: Path) -> dict | None:
    p = d / "params.json"
    return json.loads(p.read_text()) if p.is_file() else None


def trial_dir(out: Path, config: dict[str, Any], trial_id: str) -> Path:
    """``OUT/<objective>/trials/<trial id>``, or the kept record of another experiment with
    the same sample index and configuration (see the module docstring)."""
    trials = out / config["objective"] / "trials"
    own = trials / trial_id
    if own.is_dir():
        return own
    wanted = json.loads(json.dumps(config))  # as params.json stores it
    index = _sample_index(trial_id)
    for d in sorted(trials.glob(f"*_{index}")):
        if _params(d) == wanted:
            return d
    return own


def _write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
    os.replace(tmp, path)


def _score(checkpoint: Path, spec: TuneSpec) -> float:
    from activeslam.apps.evaluation import evaluate

    return float(evaluate(str(checkpoint), spec.eval_config()).levels[0].return_.mean)


def _record_divergence(d: Path, exc: Exception) -> None:
    rows = read_rows(d / "train" / "log.jsonl")
    steps = int(rows[-1]["step"]) if rows else 0
    _write_json(d / "diverged.json", {"steps": steps, "error": f"{type(exc).__name__}: {exc}"})


def run_trial(config: dict[str, Any], setup: SearchSetup, trial_id: str,
              report: Callable[[dict], None]) -> None:  # fmt: skip
    """Train and score ``config`` rung by rung (see module docstring)."""
    torch.set_num_threads(1)
    d = trial_dir(setup.out, config, trial_id)
    d.mkdir(parents=True, exist_ok=True)
    _write_json(d / "params.json", config)
    evals_path = d / "evals.json"
    evals = json.loads(evals_path.read_text()) if evals_path.is_file() else {}
    cfg = trial_config(setup.spec, config)
    for budget in setup.spec.budgets:
        if str(budget) not in evals:
            if (d / "diverged.json").is_file():
                return
            try:
                train_or_resume(replace(cfg, steps=budget), d / "train")
            except (TrainingDivergedError, torch.linalg.LinAlgError) as exc:
                _record_divergence(d, exc)
                return
            evals[str(budget)] = _score(d / "train" / "checkpoint", setup.spec)
            _write_json(evals_path, evals)
        report({"eval_return": evals[str(budget)], "steps": budget})


def search_trial(config: dict[str, Any], setup: SearchSetup) -> None:
    """A Tune trial (module level, picklable)."""
    from ray import tune

    if setup.initializer is not None:
        setup.initializer()
    run_trial(config, setup, tune.get_context().get_trial_id(), tune.report)
