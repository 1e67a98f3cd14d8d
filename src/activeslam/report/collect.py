"""Load the run directories a report is made of.

A directory is either an *evaluation* (``metrics.json`` with ``kind:
activeslam-evaluate``, written by ``activeslam evaluate``) or a *training run*
(``epochs.csv`` of the trainer). Directories are searched recursively, so
``activeslam report runs/`` picks up everything below ``runs/``.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeslam.errors import ConfigError

__all__ = ["EvalRun", "TrainRun", "collect"]


@dataclass
class EvalRun:
    """One ``activeslam evaluate`` output directory."""

    path: Path
    metrics: dict[str, Any]
    records: list[dict[str, Any]] = field(default_factory=list)

    @property
    def agent(self) -> str:
        """``bayes``, ``det`` or a baseline name; ``bayes+override`` in override mode."""
        a = self.metrics["agent"]
        if self.metrics.get("config", {}).get("mode") == "override" and a in ("bayes", "det"):
            return f"{a}+override"
        return a

    @property
    def noise(self) -> str:
        return self.metrics["noise"]

    @property
    def seed(self) -> int:
        return int(self.metrics["seed"])

    def level(self, label: str) -> dict[str, Any] | None:
        return next((s for s in self.metrics["levels"] if s["label"] == label), None)


@dataclass
class TrainRun:
    """A training run directory (its ``epochs.csv``)."""

    path: Path
    agent: str
    rows: list[dict[str, float]]


def _float(v: str) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def _load_train(d: Path) -> TrainRun:
    with open(d / "epochs.csv", newline="") as fh:
        rows = [{k: _float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    agent = "?"
    meta = d / "metrics.json"
    cfg = d / "config.yaml"
    if meta.exists():
        agent = json.loads(meta.read_text()).get("agent", agent)
    elif cfg.exists():
        for line in cfg.read_text().splitlines():
            if line.startswith("agent:"):
                agent = line.split(":", 1)[1].strip()
    return TrainRun(d, agent, rows)


def collect(dirs) -> tuple[list[EvalRun], list[TrainRun]]:
    """Evaluation and training runs found in (or below) ``dirs``."""
    evals: list[EvalRun] = []
    trains: list[TrainRun] = []
    seen: set[Path] = set()
    for d in map(Path, dirs):
        if not d.exists():
            raise ConfigError(f"report: {d} does not exist")
        candidates = [d] if d.is_file() else [d, *sorted(p.parent for p in d.rglob("*.json"))]
        candidates += [p.parent for p in d.rglob("epochs.csv")] if d.is_dir() else []
        for c in candidates:
            c = c.resolve()
            if c in seen:
                continue
            m = c / "metrics.json"
            if m.exists():
                try:
                    metrics = json.loads(m.read_text())
                except json.JSONDecodeError as exc:
                    raise ConfigError(f"{m}: not valid JSON ({exc})") from None
                if metrics.get("kind") == "activeslam-evaluate":
                    seen.add(c)
                    ep = c / "epochs.json"
                    records = json.loads(ep.read_text()) if ep.exists() else []
                    evals.append(EvalRun(c, metrics, records))
                    continue
            if (c / "epochs.csv").exists() and (c / "config.yaml").exists():
                seen.add(c)
                trains.append(_load_train(c))
    if not evals and not trains:
        raise ConfigError(f"report: no evaluation or training runs found in {list(map(str, dirs))}")
    return evals, trains
