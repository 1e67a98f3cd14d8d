"""The thesis's result tables (Tables 4.1 and 4.2), with statistics.

Format (thesis): one column per noise level, rows ``Variance``, ``SNR``,
``(Bay)Max``, ``(Bay)Avg``, ``(DET)Max``, ``(DET)Avg``. We add a ``clean``
column and rows for the median, collisions, coverage, the warning monitor
(AUROC, detection at 1% false alarms), the AUROC of the other warning signals
recorded (H(mu) for both agents, tr Sigma for Bayes), the override variant when evaluated, and
the baselines (random, forward, frontier: their clean epoch returns and
collisions, repeated in every column since they do not see the depth frame).

Cells: with one seed, the value (for ``Avg`` also the 95% t-interval of the mean
over the epochs, ``mean [lo, hi]``); with several seeds, the mean over seeds of the
per-seed value +- the half-width of the 95% t-interval over seeds.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from activeslam.report.collect import EvalRun
from activeslam.results import LevelSummary
from activeslam.robustness.statistics import mean_ci

__all__ = ["Table", "thesis_table", "THESIS_ROWS"]

THESIS_ROWS = ("Variance", "SNR", "(Bay)Max", "(Bay)Avg", "(DET)Max", "(DET)Avg")
_SHORT = {"bayes": "Bay", "det": "DET"}
_NOISE_TITLE = {
    "gaussian": "Gaussian noise (thesis Table 4.1)",
    "fgsm": "FGSM attacks (thesis Table 4.2)",
    "pgd": "PGD attacks (beyond the thesis)",
    "stealth": "Stealth PGD aimed at the variance monitor (beyond the thesis)",
}


@dataclass
class Cell:
    mean: float
    lo: float
    hi: float
    n_seeds: int

    def text(self, digits: int = 1) -> str:
        if not math.isfinite(self.mean):
            return "-"
        f = f"{{:.{-digits}g}}" if digits < 0 else f"{{:.{digits}f}}"
        if self.n_seeds >= 2 and math.isfinite(self.lo):
            return f"{f.format(self.mean)} ± {f.format((self.hi - self.lo) / 2)}"
        if self.n_seeds == 1 and math.isfinite(self.lo):
            return f"{f.format(self.mean)} [{f.format(self.lo)}, {f.format(self.hi)}]"
        return f.format(self.mean)


Row = tuple[str, list[Cell], int]
"""(row name, a cell per column, digits)."""
Getter = Callable[[LevelSummary], Any]
"""A level summary's value for a cell: a number, None, or (number, (ci lo, ci hi))."""


@dataclass
class Table:
    """A thesis-format table: ``columns`` (level labels) and named rows of cells."""

    noise: str
    title: str
    columns: list[str]
    rows: list[Row]
    """(row name, a cell per column, digits: decimals, or significant digits if negative)."""

    def markdown(self) -> str:
        head = "| | " + " | ".join(self.columns) + " |"
        sep = "|---|" + "---|" * len(self.columns)
        body = [
            f"| {name} | " + " | ".join(c.text(d) for c in cells) + " |"
            for name, cells, d in self.rows
        ]
        return "\n".join([head, sep, *body])

    def html(self) -> str:
        head = "<tr><th></th>" + "".join(f"<th>{c}</th>" for c in self.columns) + "</tr>"
        body = "".join(
            f"<tr><th>{name}</th>" + "".join(f"<td>{c.text(d)}</td>" for c in cells) + "</tr>"
            for name, cells, d in self.rows
        )
        return f"<table><caption>{self.title}</caption>{head}{body}</table>"

    def write_csv(self, path: Path) -> Path:
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["row", "level", "mean", "ci95_lo", "ci95_hi", "n_seeds"])
            for name, cells, _ in self.rows:
                for col, c in zip(self.columns, cells, strict=True):
                    w.writerow([name, col, c.mean, c.lo, c.hi, c.n_seeds])
        return path


def _level_value(runs: list[EvalRun], label: str, getter: Getter) -> Cell:
    """Across seeds: the mean of getter(level summary) +- t CI; one seed: getter's own CI.

    A value that is None or not finite (``null`` in ``metrics.json``) is left out."""
    vals, single_ci = [], None
    for r in runs:
        s = r.level(label)
        if s is None:
            continue
        v = getter(s)
        if isinstance(v, tuple):
            v, single_ci = v[0], v[1]
        if v is not None and math.isfinite(v):
            vals.append(float(v))
    if not vals:
        return Cell(math.nan, math.nan, math.nan, 0)
    if len(vals) == 1:
        lo, hi = single_ci if single_ci else (math.nan, math.nan)
        return Cell(vals[0], _f(lo), _f(hi), 1)
    m, lo, hi = mean_ci(vals)
    return Cell(m, lo, hi, len(vals))


def _f(v) -> float:
    return math.nan if v is None else float(v)


def _labels(runs: list[EvalRun]) -> list[str]:
    labels: list[str] = []
    for r in runs:
        for s in r.levels:
            if s.label not in labels:
                labels.append(s.label)
    clean = [x for x in labels if x == "clean"]
    rest = sorted((x for x in labels if x != "clean"), key=lambda x: float(x.split(":")[1]))
    return clean + rest


_SIGNALS = {
    "entropy": "H(mu)",
    "trace": "tr Sigma",
    "logit_variance": "S[a,a] logit",
    "logit_trace": "tr S logit",
    "sigma_hat": "sigma_hat",
}
"""Warning signals beyond Sigma[a_hat, a_hat] with a row of their AUROC (when recorded)."""


def _has_signal(run: EvalRun, name: str) -> bool:
    return any(name in s.signal_auroc for s in run.levels)


def _ret_max(s: LevelSummary) -> float:
    return s.return_.max


def _ret_avg(s: LevelSummary) -> tuple[float, tuple[float, float]]:
    return s.return_.mean, s.return_.ci95


def _collisions(s: LevelSummary) -> float:
    return s.collisions.mean


def _auroc(s: LevelSummary) -> float | None:
    return s.monitor.auroc if s.monitor else None


def _detection(s: LevelSummary) -> float | None:
    return s.monitor.detection_rate if s.monitor else None


def _signal(name: str) -> Getter:
    return lambda s: s.signal_auroc.get(name)


def thesis_table(runs: list[EvalRun], noise: str) -> Table:
    """The table of ``noise`` from the evaluation runs (any agents, any seeds)."""
    agents_runs = [r for r in runs if r.noise == noise]
    labels = _labels(agents_runs)
    by_agent: dict[str, list[EvalRun]] = {}
    for r in agents_runs:
        by_agent.setdefault(r.agent, []).append(r)
    bay = by_agent.get("bayes", [])
    det = by_agent.get("det", [])
    ref = bay or det or next(iter(by_agent.values()), [])

    def row(runs_: list[EvalRun], getter: Getter) -> list[Cell]:
        return [_level_value(runs_, lb, getter) for lb in labels]

    rows: list[Row] = [
        ("Variance", row(bay, lambda s: s.variance), -4),
        ("SNR", row(ref, lambda s: s.snr_db), 1),
        ("(Bay)Max", row(bay, _ret_max), 1),
        ("(Bay)Avg", row(bay, _ret_avg), 1),
        ("(DET)Max", row(det, _ret_max), 1),
        ("(DET)Avg", row(det, _ret_avg), 1),
    ]
    for agent in ("bayes", "det"):
        if rs := by_agent.get(agent, []):
            short = _SHORT[agent]
            rows.append((f"({short})Median", row(rs, lambda s: s.return_.median), 1))
            rows.append((f"({short})Collisions", row(rs, _collisions), 2))
            rows.append((f"({short})Coverage", row(rs, lambda s: s.coverage.mean), 3))
    if bay:
        rows.append(("(Bay)AUROC", row(bay, _auroc), 3))
        rows.append(("(Bay)Detect@1%FA", row(bay, _detection), 3))
    for agent in ("bayes", "det"):
        rs = by_agent.get(agent, [])
        for name in [n for n in _SIGNALS if any(_has_signal(r, n) for r in rs)]:
            rows.append((f"({_SHORT[agent]})AUROC {_SIGNALS[name]}", row(rs, _signal(name)), 3))
    for agent in sorted(a for a in by_agent if "+" in a):  # other acting modes
        base, _, mode = agent.partition("+")
        rs, short = by_agent[agent], f"{_SHORT.get(base, base)}+{mode}"
        rows.append((f"({short})Avg", row(rs, _ret_avg), 1))
        rows.append((f"({short})Collisions", row(rs, _collisions), 2))
        if mode == "override":
            rows.append((f"({short})OverrideRate", row(rs, lambda s: s.override_rate), 3))
    return Table(noise, _NOISE_TITLE.get(noise, noise), labels, rows)


def baseline_rows(runs: list[EvalRun], columns: list[str]) -> list[Row]:
    """Reference rows of the baselines (clean), repeated across ``columns``."""
    rows = []
    for name in ("random", "forward", "frontier"):
        rs = [r for r in runs if r.agent == name]
        if not rs:
            continue
        avg = _level_value(rs, "clean", _ret_avg)
        col = _level_value(rs, "clean", _collisions)
        rows.append((f"({name})Avg", [avg] * len(columns), 1))
        rows.append((f"({name})Collisions", [col] * len(columns), 2))
    return rows
