"""The detection tables: one row per (method, signal, shift, level, direction).

Each row gives, for every metric of :mod:`~activeslam.apps.detection.metrics`, the mean
over networks with its two-stage bootstrap 95 % interval (epochs within a network, then
networks) and the Student-t interval across networks. Direction ``high`` is the thesis's
(alarm when the signal is high); ``reversed`` (alarm when it is low) is reported
separately and labelled, never swapped in silently. ``sigma_hat`` is a row of every
method, on the very frames the method scored.
"""

from __future__ import annotations

import csv
import json
import math
import zlib
from collections import defaultdict
from pathlib import Path

import numpy as np

from activeslam.apps.detection.goals import adaptive_markdown, goals_markdown
from activeslam.apps.detection.methods import METHODS
from activeslam.apps.detection.metrics import METRICS, Scores, across_networks, network_metrics
from activeslam.apps.detection.shifts import FAMILIES, family_of

__all__ = ["DIRECTIONS", "load_scores", "detection_rows", "write_detection"]

DIRECTIONS = ("high", "reversed")


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray], np.ndarray, np.ndarray]:
    with np.load(path) as z:
        case = json.loads(str(z["case"]))
        signals = {k.removeprefix("signal_"): z[k] for k in z.files if k.startswith("signal_")}
        return case, signals, z["epoch"], z["snr_db"]


def load_scores(out: str | Path) -> dict[tuple[str, str], dict]:
    """(method, driver) -> {"clean": (signals, epoch), "cases": {key: (case, signals, epoch,
    snr)}}, from ``OUT/scores``."""
    found: dict[tuple[str, str], dict] = {}
    for d in sorted(Path(out, "scores").glob("*/*")):
        clean = d / "clean.npz"
        if not clean.is_file():
            continue
        _, signals, epoch, _ = _read(clean)
        cases = {p.stem: _read(p) for p in sorted(d.glob("*.npz")) if p.stem != "clean"}
        found[d.parent.name, d.name] = {"clean": (signals, epoch), "cases": cases}
    return found


def _with_novel_pooled(cases: dict) -> dict:
    """Add ``novel_all``: the frames of every novel place together."""
    novel = [v for k, v in cases.items() if k.startswith("novel_")]
    if len(novel) < 2:
        return cases
    sig = {s: np.concatenate([v[1][s] for v in novel]) for s in novel[0][1]}
    epoch = np.concatenate([v[2] for v in novel])
    case = {"kind": "novel", "level": 0.0, "signal": None, "world": "all"}
    return {**cases, "novel_all": (case, sig, epoch, np.full(len(epoch), np.nan))}


def _signals(method: str) -> tuple[str, ...]:
    """The signals a method's rows show: its own and sigma_hat (a score file may hold more)."""
    return (*METHODS[method].signals, "sigma_hat") if method in METHODS else ()


def world_label(world: str) -> str:
    """A world's name in the tables: a built-in or procedural name as is, a file by its
    stem (its folder's name for a map file called ``map``)."""
    if "/" not in world:
        return world
    path = Path(world)
    return path.parent.name if path.stem == "map" else path.stem


def _row_key(method: str, signal: str, case: dict, direction: str) -> tuple:
    shift = "novel" if case["kind"] == "novel" else (
        f"stealth_{case['signal']}" if case["kind"] == "stealth" else case["kind"])  # fmt: skip
    level = world_label(case["world"]) if case["kind"] == "novel" else f"{case['level']:g}"
    return method, signal, family_of(case["kind"]), shift, level, direction


def _group(found: dict, boot: int) -> dict[tuple, list]:
    """Row key -> [(NetworkMetrics, SNR values)] over the method's drivers."""
    groups: dict[tuple, list] = defaultdict(list)
    for (method, driver), data in found.items():
        neg_sig, neg_epoch = data["clean"]
        for key, (case, sig, epoch, snr) in _with_novel_pooled(data["cases"]).items():
            paired = case["kind"] != "novel"
            for s in (s for s in sig if s in _signals(method)):
                sc = Scores(neg_sig[s], neg_epoch, sig[s], epoch, paired)
                for direction in DIRECTIONS:
                    use = sc if direction == "high" else sc.reversed()
                    seed = zlib.crc32(f"{method}/{driver}/{key}/{s}/{direction}".encode())
                    nm = network_metrics(use, boot=boot, seed=seed)
                    groups[_row_key(method, s, case, direction)].append((nm, snr))
    return groups


def detection_rows(found: dict, boot: int = 500) -> list[dict]:
    """Every row of ``detection.csv`` (see module docstring) from :func:`load_scores`'s
    ``found``."""
    rows = []
    for key, parts in sorted(_group(found, boot).items()):
        method, signal, family, shift, level, direction = key
        snr = np.concatenate([p[1] for p in parts])
        snr = snr[np.isfinite(snr)]
        stats = across_networks([p[0] for p in parts], seed=len(rows))
        rows.append({
            "method": method, "signal": signal, "family": family, "shift": shift,
            "level": level, "direction": direction,
            "n_clean": sum(p[0].n_neg for p in parts), "n_shifted": sum(p[0].n_pos for p in parts),
            "snr_db": float(np.median(snr)) if snr.size else math.nan, **stats,
        })  # fmt: skip
    return rows


def _cell(row: dict, metric: str = "auroc") -> str:
    lo, hi = row[f"{metric}_lo"], row[f"{metric}_hi"]
    return f"{row[metric]:.2f} [{lo:.2f}, {hi:.2f}]"


def _level_sort(level: str):
    try:
        return (0, float(level), "")
    except ValueError:
        return (1, 0.0, level)


def markdown(rows: list[dict], direction: str) -> str:
    """One table per shift family: rows (method, signal), columns (shift, level): AUROC."""
    parts = []
    for family in FAMILIES:
        sel = [r for r in rows if r["family"] == family and r["direction"] == direction]
        cols = sorted({(r["shift"], r["level"]) for r in sel},
                      key=lambda c: (c[0], _level_sort(c[1])))  # fmt: skip
        if not cols:
            continue
        cell = {(r["method"], r["signal"], r["shift"], r["level"]): r for r in sel}
        head = ["method", "signal", *[f"{s} {lv}" for s, lv in cols]]
        lines = [f"### {family} — alarm on {'high' if direction == 'high' else 'low (reversed)'}",
                 "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]  # fmt: skip
        for m, s in sorted({(r["method"], r["signal"]) for r in sel}):
            vals = [_cell(cell[m, s, *c]) if (m, s, *c) in cell else "" for c in cols]
            lines.append("| " + " | ".join([m, s, *vals]) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts)


def write_detection(out: str | Path, rows: list[dict]) -> dict[str, Path]:
    """``detection.csv`` and ``detection.md`` in ``out``."""
    out = Path(out)
    fields = list(rows[0]) if rows else ["method"]
    with open(out / "detection.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)
    head = ("Cells: AUROC, mean over networks [two-stage bootstrap 95 % interval: epochs "
            "within a network, then networks]. detection.csv adds TPR at 1 % and 5 % false "
            f"alarms, FPR at 95 % detection, the t interval across networks and SNR. Metrics: "
            f"{', '.join(METRICS)}.")  # fmt: skip
    parts = [
        goals_markdown(rows),
        adaptive_markdown(rows),
        *(markdown(rows, d) for d in DIRECTIONS),
    ]
    body = "\n\n".join(p for p in parts if p)
    (out / "detection.md").write_text(f"# Detection\n\n{head}\n\n{body}\n")
    return {"csv": out / "detection.csv", "md": out / "detection.md"}
