"""A benchmark's tables: ``episodes.csv``, ``summary.csv`` and ``summary.md``.

- ``episodes.csv``: one row per policy x network x episode (the world, spawn seed and
  start pose, then the metrics of :mod:`.metrics`);
- ``summary.csv``: one row per policy x metric: the median, the quartiles and the mean
  over all the policy's runs (every network's episodes pooled), and for a learned policy of two
  networks or more the mean over networks of each network's mean with its Student-t
  95 % interval across networks (:func:`~activeslam.robustness.statistics.mean_ci`);
- ``summary.md``: the medians [quartiles] per policy, then the means across networks.

``steps_to_90`` is censored at the budget: a run that never reached 90 % counts as
later than any that did; a quartile that needs such a run (even as an interpolation
end) is ``inf`` ("> S" in ``summary.md``), and a network with such a run has no mean
(nor has the policy then).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from activeslam.apps.benchmark.metrics import metric_names
from activeslam.robustness.statistics import mean_ci

__all__ = ["episode_rows", "summary_rows", "write_csv", "write_markdown"]

_ID = ("policy", "network", "network_index", "episode", "world", "spawn_seed",
       "start_x", "start_y", "start_yaw", "steps_run", "complete")  # fmt: skip


def episode_rows(records: list[tuple[str, dict]], steps: int) -> list[dict]:
    """``episodes.csv``'s rows from (policy name, record) pairs."""
    rows = []
    for name, rec in records:
        key = rec["key"]
        x, y, yaw = rec["start"]
        row = dict(zip(_ID, (name, key["network"], rec["network_index"], rec["episode"],
                             key["world"], key["seed"], x, y, yaw, rec["steps_run"],
                             rec["complete"]), strict=True))  # fmt: skip
        row.update({m: rec["metrics"][m] for m in metric_names(steps)})
        row["wall_s"] = rec["wall_s"]
        rows.append(row)
    return rows


def _quartiles(x: np.ndarray, censored: bool) -> tuple[float, float, float]:
    """(median, q25, q75) (linear); ``censored``: NaN values are censored, later than all
    others, and a quantile that needs one is inf."""
    if not censored:
        x = x[np.isfinite(x)]
    else:
        x = np.where(np.isnan(x), math.inf, x)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    x = np.sort(x)
    out = []
    for q in (0.5, 0.25, 0.75):
        h = (x.size - 1) * q
        lo, hi = int(math.floor(h)), int(math.ceil(h))
        out.append(math.inf if math.isinf(x[hi]) else float(x[lo] + (h - lo) * (x[hi] - x[lo])))
    return out[0], out[1], out[2]


def _across_networks(rows: list[dict], metric: str) -> tuple[float, float, float]:
    """(mean, lo, hi) over networks of each network's mean; NaN if a network has none."""
    nets: dict[int, list[float]] = {}
    for r in rows:
        nets.setdefault(r["network_index"], []).append(r[metric])
    means = [float(np.mean(v)) for v in nets.values()]
    if len(means) < 2 or not all(math.isfinite(m) for m in means):
        return math.nan, math.nan, math.nan
    return mean_ci(means)


def summary_rows(rows: list[dict], policies: list[str], steps: int) -> list[dict]:
    """``summary.csv``'s rows: per policy (in order) and metric, see the module docstring."""
    out = []
    for name in policies:
        mine = [r for r in rows if r["policy"] == name]
        n_nets = len({r["network_index"] for r in mine})
        for metric in metric_names(steps):
            x = np.array([r[metric] for r in mine], dtype=np.float64)
            med, q25, q75 = _quartiles(x, censored=metric == "steps_to_90")
            mean, lo, hi = _across_networks(mine, metric)
            pooled = float(np.mean(x)) if x.size and np.isfinite(x).all() else math.nan
            out.append({"policy": name, "metric": metric, "runs": len(mine),
                        "networks": n_nets, "median": med, "q25": q25, "q75": q75, "mean": pooled,
                        "net_mean": mean, "net_ci_lo": lo, "net_ci_hi": hi})  # fmt: skip
    return out


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_csv(path: Path, rows: list[dict]) -> Path:
    """``rows`` as CSV (NaN as an empty cell)."""
    with open(path, "w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: _cell(v) for k, v in r.items()} for r in rows)
    return path


def _fmt(metric: str, v: float, steps: int) -> str:
    if math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return f"> {steps}"
    if metric.startswith("coverage_") or metric == "reached_90":
        return f"{100 * v:.0f}"
    return f"{v:.0f}" if v == round(v) and abs(v) < 1e6 else f"{v:.3g}"


_HEAD = {"steps_to_90": "steps to 90 %", "reached_90": "reached 90 % [%]",
         "path_length": "path [m]", "collisions": "collisions", "ate": "ATE [m]",
         "d_opt_final": "final D-opt", "loop_closures": "loop closures"}  # fmt: skip


def _header(metric: str) -> str:
    return _HEAD.get(metric) or f"coverage @{metric.removeprefix('coverage_')} [%]"


def write_markdown(path: Path, summary: list[dict], steps: int, title: str) -> Path:
    """``summary.md``: medians [quartiles] per policy; means across networks where any."""
    metrics = metric_names(steps)
    by = {(r["policy"], r["metric"]): r for r in summary}
    names = list(dict.fromkeys(r["policy"] for r in summary))
    lines = [f"# {title}", "", "Median [25th, 75th percentile] over runs (reached 90 %: share "
             "of runs).", "", _row(["policy", "networks", "runs", *map(_header, metrics)]),
             _row(["---"] * (3 + len(metrics)))]  # fmt: skip
    for name in names:
        first = by[(name, metrics[0])]
        lines.append(_row([name, first["networks"], first["runs"],
                           *(_median_cell(by[(name, m)], steps) for m in metrics)]))  # fmt: skip
    multi = [n for n in names if by[(n, metrics[0])]["networks"] >= 2]
    if multi:
        lines += ["", "Mean over networks of each network's mean (95 % t interval across "
                  "networks).", "", _row(["policy", "networks", *map(_header, metrics)]),
                  _row(["---"] * (2 + len(metrics)))]  # fmt: skip
        for name in multi:
            cells = [_mean_cell(by[(name, m)], steps) for m in metrics]
            lines.append(_row([name, by[(name, metrics[0])]["networks"], *cells]))
    path.write_text("\n".join(lines) + "\n")
    return path


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _median_cell(r: dict, steps: int) -> str:
    m = r["metric"]
    if m == "reached_90":
        return _fmt(m, r["mean"], steps)
    return f"{_fmt(m, r['median'], steps)} [{_fmt(m, r['q25'], steps)}, {_fmt(m, r['q75'], steps)}]"


def _mean_cell(r: dict, steps: int) -> str:
    m = r["metric"]
    if math.isnan(r["net_mean"]):
        return "n/a"
    return (f"{_fmt(m, r['net_mean'], steps)} ({_fmt(m, r['net_ci_lo'], steps)}, "
            f"{_fmt(m, r['net_ci_hi'], steps)})")  # fmt: skip
