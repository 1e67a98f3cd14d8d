"""A sweep's tables, with the trained network as the unit.

- ``networks.csv``: one row per (network, protocol, world, mode, evaluation seed, level):
  the network's mean epoch return with its epoch-level 95 % interval, collisions, coverage,
  action variance and SNR.
- ``summary.csv``: one row per (method, protocol, world, mode, level): the mean over
  networks of each network's mean return, its Student-t and bootstrap 95 % intervals
  across networks, the same for retention (return / the network's clean return), and,
  as a secondary column, the interval over all the method's epochs pooled.
- ``differences.csv``: per method pair and level, the difference of the means over
  networks (return and retention), its Welch and bootstrap intervals, and the
  permutation and Mann-Whitney p-values (:mod:`activeslam.robustness.networks`).
- ``modes.csv``: per method, acting mode other than ``greedy`` and level, the paired
  difference mode - greedy on the same networks (return, collisions, coverage), with
  paired t and bootstrap intervals and the sign-flip and Wilcoxon p-values.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np
from scipy import stats

from activeslam.apps.sweep.plan import EvalRun, Network
from activeslam.results import EvaluationResult, read_result
from activeslam.robustness.networks import (
    MethodDifference,
    across_networks,
    method_difference,
    paired_difference,
    retention,
)
from activeslam.robustness.statistics import mean_ci

__all__ = ["network_rows", "summary_rows", "difference_rows", "mode_rows", "write_tables"]

_CELL = ("protocol", "world", "mode", "noise", "level")


def _epochs(run_dir: Path) -> dict[str, list[dict]]:
    by_label: dict[str, list[dict]] = defaultdict(list)
    for rec in json.loads((run_dir / "epochs.json").read_text()):
        by_label[rec["label"]].append(rec)
    return by_label


def _row(net: Network, run: EvalRun, result: EvaluationResult, level, epochs) -> dict:
    returns = [e["return"] for e in epochs]
    m, lo, hi = mean_ci(returns)
    return {
        "method": net.method, "seed": "" if net.seed is None else net.seed,
        "network": net.name, "protocol": result.protocol, "world": result.world,
        "mode": run.config.mode, "eval_seed": result.seed, "noise": level.noise,
        "level": level.level, "label": level.label, "epochs": len(epochs),
        "return_mean": m, "return_ci_lo": lo, "return_ci_hi": hi,
        "return_std": float(np.std(returns, ddof=1)) if len(returns) > 1 else math.nan,
        "collisions_mean": float(np.mean([e["collisions"] for e in epochs])),
        "coverage_mean": float(np.mean([e["coverage"] for e in epochs])),
        "variance_mean": level.variance, "snr_db": level.snr_db,
    }  # fmt: skip


def network_rows(out: Path, plan: list[tuple[Network, list[EvalRun]]]) -> list[dict]:
    """``networks.csv``'s rows from the finished runs (the clean level once per group)."""
    rows, seen = [], set()
    for net, runs in plan:
        for run in runs:
            d = run.directory(out, net)
            if not (d / "metrics.json").is_file():
                continue
            result = read_result(d / "metrics.json", EvaluationResult)
            epochs = _epochs(d)
            for level in result.levels:
                key = (net.name, run.group, level.label)
                if key not in seen:
                    seen.add(key)
                    rows.append(_row(net, run, result, level, epochs[level.label]))
    return rows


def _cells(rows: list[dict]):
    """(cell, method) -> {network: row}, over the cells of the rows."""
    cells: dict[tuple, dict[str, dict[str, list[dict]]]] = defaultdict(lambda: defaultdict(dict))
    for r in rows:
        cell = tuple(r[k] for k in _CELL)
        cells[cell][r["method"]].setdefault(r["network"], []).append(r)
    return cells


def _network_mean(rows: list[dict], field: str) -> float:
    """A network's mean over its evaluation seeds, weighted by their epochs."""
    w = np.array([r["epochs"] for r in rows], dtype=float)
    return float(np.dot(w, [r[field] for r in rows]) / w.sum())


def _clean_key(cell: tuple) -> tuple:
    protocol, world, mode, _, _ = cell
    return (protocol, world, mode, "none", 0.0)


def _values(cells, cell, method, field="return_mean"):
    """{network: its mean of ``field``} of one method in one cell."""
    return {n: _network_mean(rs, field) for n, rs in cells.get(cell, {}).get(method, {}).items()}


def _retentions(cells, cell, method) -> tuple[list[float], list[float]]:
    level = _values(cells, cell, method)
    clean = _values(cells, _clean_key(cell), method)
    nets = sorted(set(level) & set(clean))
    return [level[n] for n in nets], [clean[n] for n in nets]


def summary_rows(rows: list[dict], seed: int = 0) -> list[dict]:
    """``summary.csv``'s rows: across-network statistics per method and cell."""
    cells = _cells(rows)
    out = []
    for cell in sorted(cells, key=_sort_key):
        for method in sorted(cells[cell]):
            nets = cells[cell][method]
            a = across_networks(list(_values(cells, cell, method).values()), seed)
            r = retention(*_retentions(cells, cell, method), seed)
            pooled = _pooled_ci(nets)
            out.append({
                **dict(zip(_CELL, cell, strict=True)), "method": method,
                "networks": a.n_networks, "epochs": sum(x["epochs"] for v in nets.values() for x in v),
                "return_mean": a.mean, "return_ci_lo": a.ci95[0], "return_ci_hi": a.ci95[1],
                "return_boot_lo": a.ci95_boot[0], "return_boot_hi": a.ci95_boot[1],
                "retention_mean": r.mean, "retention_ci_lo": r.ci95[0], "retention_ci_hi": r.ci95[1],
                "epoch_ci_lo": pooled[0], "epoch_ci_hi": pooled[1],
                "collisions_mean": _mean_of(nets, "collisions_mean"),
                "coverage_mean": _mean_of(nets, "coverage_mean"),
                "variance_mean": _mean_of(nets, "variance_mean"),
            })  # fmt: skip
    return out


def _pooled_ci(nets: dict[str, list[dict]]) -> tuple[float, float]:
    """Epoch-level Student-t interval: every epoch of every network as one sample (the
    secondary column; it ignores that the epochs of one network share its weights). The
    pooled variance comes from each row's mean, standard deviation and epoch count."""
    rows = [r for rs in nets.values() for r in rs]
    n = np.array([r["epochs"] for r in rows], dtype=float)
    m = np.array([r["return_mean"] for r in rows])
    sd = np.array([r["return_std"] for r in rows])
    total = n.sum()
    if total < 2 or not np.all(np.isfinite(sd[n > 1])):
        return math.nan, math.nan
    grand = float(np.dot(n, m) / total)
    ss = float(np.sum(np.where(n > 1, (n - 1) * sd**2, 0.0)) + np.dot(n, (m - grand) ** 2))
    half = float(stats.t.ppf(0.975, total - 1)) * math.sqrt(ss / (total - 1) / total)
    return grand - half, grand + half


def _mean_of(nets: dict[str, list[dict]], field: str) -> float:
    vals = [_network_mean(rs, field) for rs in nets.values()
            if all(r[field] is not None for r in rs)]  # fmt: skip
    return float(np.mean(vals)) if vals else math.nan


def difference_rows(rows: list[dict], pairs, seed: int = 0) -> list[dict]:
    """``differences.csv``'s rows: method a - method b per cell, return and retention."""
    cells = _cells(rows)
    out = []
    for cell in sorted(cells, key=_sort_key):
        for a, b in pairs:
            if a not in cells[cell] or b not in cells[cell]:
                continue
            d = method_difference(list(_values(cells, cell, a).values()),
                                  list(_values(cells, cell, b).values()), seed)  # fmt: skip
            dr = _retention_difference(cells, cell, a, b, seed)
            out.append({
                **dict(zip(_CELL, cell, strict=True)), "a": a, "b": b,
                "return_diff": d.difference, "return_ci_lo": d.ci95[0], "return_ci_hi": d.ci95[1],
                "return_boot_lo": d.ci95_boot[0], "return_boot_hi": d.ci95_boot[1],
                "p_permutation": d.p_permutation, "p_mannwhitney": d.p_mannwhitney,
                "retention_diff": dr.difference, "retention_ci_lo": dr.ci95[0],
                "retention_ci_hi": dr.ci95[1], "retention_p_permutation": dr.p_permutation,
            })  # fmt: skip
    return out


_MODE_FIELDS = {"return": "return_mean", "collisions": "collisions_mean",
                "coverage": "coverage_mean"}  # fmt: skip


def mode_rows(rows: list[dict], seed: int = 0) -> list[dict]:
    """``modes.csv``'s rows: each acting mode against greedy acting, network by network."""
    cells = _cells(rows)
    out = []
    for cell in sorted(cells, key=_sort_key):
        protocol, world, mode, noise, level = cell
        greedy = (protocol, world, "greedy", noise, level)
        if mode == "greedy" or greedy not in cells:
            continue
        for method in sorted(set(cells[cell]) & set(cells[greedy])):
            row = {**dict(zip(_CELL, cell, strict=True)), "method": method}
            for name, field in _MODE_FIELDS.items():
                row.update(_paired_columns(name, _values(cells, cell, method, field),
                                           _values(cells, greedy, method, field), seed))  # fmt: skip
            out.append(row)
    return out


def _paired_columns(name: str, mode: dict[str, float], greedy: dict[str, float], seed: int):
    """``<name>_greedy``, ``_diff``, its paired t and bootstrap intervals and p-values."""
    nets = sorted(set(mode) & set(greedy))
    d = paired_difference([mode[n] for n in nets], [greedy[n] for n in nets], seed)
    return {
        f"{name}_networks": d.n_networks, f"{name}_greedy": float(np.mean([greedy[n] for n in nets])),
        f"{name}_diff": d.difference, f"{name}_ci_lo": d.ci95[0], f"{name}_ci_hi": d.ci95[1],
        f"{name}_boot_lo": d.ci95_boot[0], f"{name}_boot_hi": d.ci95_boot[1],
        f"{name}_p_permutation": d.p_permutation, f"{name}_p_wilcoxon": d.p_wilcoxon,
    }  # fmt: skip


def _retention_difference(cells, cell, a: str, b: str, seed: int) -> MethodDifference:
    """Retention of a - retention of b (NaN at the clean level, where both are 1)."""
    if cell[3] == "none":
        nan2 = (math.nan, math.nan)
        return MethodDifference(math.nan, nan2, nan2, math.nan, math.nan)
    ra, rb = (_ratio(*_retentions(cells, cell, m)) for m in (a, b))
    return method_difference(ra, rb, seed)


def _ratio(level: list[float], clean: list[float]) -> list[float]:
    return [x / c if c != 0 else math.nan for x, c in zip(level, clean, strict=True)]


def _sort_key(cell: tuple):
    protocol, world, mode, noise, level = cell
    return (protocol, world, mode, noise != "none", noise, level)


def _write_csv(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w", newline="") as fh:
        if rows:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
            w.writeheader()
            w.writerows({k: _fmt(v) for k, v in r.items()} for r in rows)
    tmp.replace(path)


def _fmt(v):
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return "" if v is None else v


def write_tables(out: Path, plan, pairs, seed: int = 0,
                 dest: Path | None = None) -> dict[str, list[dict]]:  # fmt: skip
    """Write ``networks.csv``, ``summary.csv``, ``differences.csv`` and (with acting modes
    other than greedy) ``modes.csv`` of the finished runs under ``out`` into ``dest``
    (default ``out``)."""
    rows = network_rows(out, plan)
    tables = {"networks": rows, "summary": summary_rows(rows, seed),
              "differences": difference_rows(rows, pairs, seed),
              "modes": mode_rows(rows, seed)}  # fmt: skip
    for name, table in tables.items():
        if name != "modes" or table:  # modes.csv only for a sweep with non-greedy modes
            _write_csv(Path(dest or out) / f"{name}.csv", table)
    return tables
