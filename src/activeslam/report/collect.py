"""Load the run directories a report is made of.

A directory is either an *evaluation* (``metrics.json`` with ``kind:
activeslam-evaluate``, written by ``activeslam evaluate``; read back as an
:class:`~activeslam.results.EvaluationResult`, its ``epochs.json`` as
:class:`~activeslam.results.EpochRecord` s) or a *training run* (``epochs.csv`` and
``config.yaml`` of the trainer). Directories are searched recursively, so
``activeslam report runs/`` picks up everything below ``runs/``.

An evaluation written by an older activeslam (no ``schema_version``) or of another
schema version is a :class:`~activeslam.errors.ResultError` (one line, exit 2 from the
CLI; docs/design.md, "CLI contract"): run it again.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from activeslam.errors import ConfigError, ResultError
from activeslam.results import EpochRecord, EvaluationResult, LevelSummary, from_json, read_result

__all__ = ["EvalRun", "TrainRun", "collect"]


@dataclass
class EvalRun:
    """One ``activeslam evaluate`` output directory."""

    path: Path
    result: EvaluationResult
    records: list[EpochRecord] = field(default_factory=list)

    @property
    def agent(self) -> str:
        """``bayes``, ``det`` or a baseline name; ``bayes+MODE`` (e.g. ``bayes+override``)
        when acting in another mode than greedy."""
        a = self.result.agent
        if self.result.mode != "greedy" and a in ("bayes", "det"):
            return f"{a}+{self.result.mode}"
        return a

    @property
    def noise(self) -> str:
        return self.result.noise

    @property
    def seed(self) -> int:
        return self.result.seed

    @property
    def levels(self) -> list[LevelSummary]:
        return self.result.levels

    def level(self, label: str) -> LevelSummary | None:
        return self.result.level(label)


@dataclass
class TrainRun:
    """A training run directory (its ``epochs.csv``), or an exported network with its
    training curve (``epochs.csv`` next to ``meta.json``, as in ``models/zoo``)."""

    path: Path
    agent: str
    rows: list[dict[str, float]]
    method: str = ""
    """``det``, ``bayes`` (the ``split`` objective) or ``bayes-<objective>``: what the
    learning-curve bands group by (default: ``agent``)."""

    def __post_init__(self) -> None:
        self.method = self.method or self.agent


def train_method(agent: str, config: dict) -> str:
    """The method a training config stands for: ``det``, ``bayes`` for the shipped
    ``split`` objective, else ``bayes-<objective>``; prefixed ``explorer-`` when it trains
    with the ``exploration`` reward."""
    objective = (config.get("a2c") or {}).get("objective", "split")
    method = agent if agent != "bayes" or objective == "split" else f"bayes-{objective}"
    reward = (config.get("env") or {}).get("reward")
    preset = reward.get("preset") if isinstance(reward, dict) else reward
    return f"explorer-{method}" if preset == "exploration" else method


def _float(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _load_train(d: Path) -> TrainRun:
    with open(d / "epochs.csv", newline="") as fh:
        rows = [{k: _float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    if (d / "config.yaml").exists():  # a training run
        config = yaml.safe_load((d / "config.yaml").read_text()) or {}
    else:  # an exported network: its meta.json holds the training config
        config = (_read_json(d / "meta.json") or {}).get("config") or {}
    agent = str(config.get("agent") or "?")
    if agent == "?" and (d / "metrics.json").exists():
        agent = _read_json(d / "metrics.json").get("agent", agent)
    return TrainRun(d, agent, rows, train_method(agent, config))


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultError(f"{path}: not valid JSON ({exc})") from None


def _is_evaluation(metrics: Path) -> bool:
    data = _read_json(metrics)
    return isinstance(data, dict) and data.get("kind") == EvaluationResult.KIND


def _load_eval(d: Path) -> EvalRun:
    """The evaluation in ``d``: its ``metrics.json`` and (if there) ``epochs.json``."""
    result = read_result(d / "metrics.json", EvaluationResult)
    ep = d / "epochs.json"
    records: list[EpochRecord] = []
    if ep.exists():
        data = _read_json(ep)
        if not isinstance(data, list):
            raise ResultError(f"{ep}: expected a list of epoch records, got {type(data).__name__}")
        records = [from_json(EpochRecord, x, f"{ep}[{i}]") for i, x in enumerate(data)]
    return EvalRun(d, result, records)


def _candidates(d: Path) -> list[Path]:
    """``d`` and every directory below it that may be a run."""
    if d.is_file():
        return [d]
    return [
        d,
        *sorted(p.parent for p in d.rglob("*.json")),
        *(p.parent for p in d.rglob("epochs.csv")),
    ]


def collect(dirs) -> tuple[list[EvalRun], list[TrainRun]]:
    """Evaluation and training runs found in (or below) ``dirs``."""
    evals: list[EvalRun] = []
    trains: list[TrainRun] = []
    seen: set[Path] = set()
    for d in map(Path, dirs):
        if not d.exists():
            raise ConfigError(f"report: {d} does not exist")
        for c in _candidates(d):
            c = c.resolve()
            if c in seen:
                continue
            if (c / "metrics.json").exists() and _is_evaluation(c / "metrics.json"):
                seen.add(c)
                evals.append(_load_eval(c))
            elif (c / "epochs.csv").exists() and any(
                (c / f).exists() for f in ("config.yaml", "meta.json")
            ):
                seen.add(c)
                trains.append(_load_train(c))
    studies = [d for d in map(Path, dirs) if (d / "detection.md").is_file()]
    if not evals and not trains and not studies:
        raise ConfigError(f"report: no evaluation, training or detection runs found in "
                          f"{list(map(str, dirs))}")  # fmt: skip
    return evals, trains
