"""The headline tables of a sweep: across-network means and intervals per method and
level, retention, and the method difference with its interval and test, as Markdown or
HTML, from the sweep's ``summary.csv`` and ``differences.csv``
(:mod:`activeslam.apps.sweep.tables`)."""

from __future__ import annotations

import csv
import html
import math
from collections import defaultdict
from pathlib import Path

__all__ = ["headline_html", "headline_markdown", "read_sweep_tables", "sweep_dirs"]

HEADER_NOTE = (
    "Intervals are 95 % Student-t intervals **across networks** (each network's mean epoch "
    "return is one sample; n = networks); *epoch CI* is the secondary interval over all "
    "epochs of all networks pooled, which ignores that epochs of one network share its "
    "weights. Retention = return at the level / the same network's clean return. "
    "Difference = mean of method a - mean of method b over networks, Welch interval, exact "
    "or Monte Carlo permutation p-value."
)


def _num(v: float, digits: int = 1) -> str:
    return "n/a" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def _ci(lo: float, hi: float, digits: int = 1) -> str:
    return f"[{_num(lo, digits)}, {_num(hi, digits)}]"


def _level_name(row: dict) -> str:
    return "clean" if row["noise"] == "none" else f"{row['noise']} {row['level']:g}"


def _method_cell(r: dict) -> str:
    return (f"{_num(r['return_mean'])} {_ci(r['return_ci_lo'], r['return_ci_hi'])} "
            f"(n={r['networks']}); ret {_num(r['retention_mean'], 2)} "
            f"{_ci(r['retention_ci_lo'], r['retention_ci_hi'], 2)}; "
            f"epoch CI {_ci(r['epoch_ci_lo'], r['epoch_ci_hi'])}")  # fmt: skip


def _diff_cell(d: dict) -> str:
    return (f"{_num(d['return_diff'])} {_ci(d['return_ci_lo'], d['return_ci_hi'])}, "
            f"p={_num(d['p_permutation'], 3)}; ret {_num(d['retention_diff'], 2)} "
            f"{_ci(d['retention_ci_lo'], d['retention_ci_hi'], 2)}")  # fmt: skip


def _tables(summary: list[dict], differences: list[dict]):
    """(heading, header, rows) per (protocol, world, mode): a row per level, a column per
    method and per method difference."""
    groups: dict[tuple, dict] = defaultdict(lambda: {"rows": defaultdict(dict), "diffs": {}})
    for r in summary:
        g = groups[(r["protocol"], r["world"], r["mode"])]
        g["rows"][(r["noise"], r["level"])][r["method"]] = r
    for d in differences:
        g = groups[(d["protocol"], d["world"], d["mode"])]
        g["diffs"].setdefault((d["noise"], d["level"]), {})[f"{d['a']} - {d['b']}"] = d
    for (protocol, world, mode), g in groups.items():
        methods = sorted({m for cell in g["rows"].values() for m in cell})
        pairs = sorted({p for cell in g["diffs"].values() for p in cell})
        header = ["level"] + [f"{m}: return [95 % CI across networks]" for m in methods]
        header += [f"{p}: difference [95 % CI]" for p in pairs]
        rows = []
        for key, cell in g["rows"].items():
            diffs = g["diffs"].get(key, {})
            rows.append([_level_name(next(iter(cell.values())))]
                        + [_method_cell(cell[m]) if m in cell else "" for m in methods]
                        + [_diff_cell(diffs[p]) if p in diffs else "" for p in pairs])  # fmt: skip
        yield f"protocol {protocol}, world {world}, {mode} actions", header, rows


def headline_markdown(summary: list[dict], differences: list[dict], title: str,
                      depth: int = 1) -> str:  # fmt: skip
    """The headline tables as Markdown: ``title`` (a heading of ``depth``), the note on
    intervals, then a table per group under headings one deeper."""
    lines = [f"{'#' * depth} {title}", "", HEADER_NOTE, ""]
    for heading, header, rows in _tables(summary, differences):
        lines += [
            f"{'#' * (depth + 1)} {heading}",
            "",
            "| " + " | ".join(header) + " |",
            "|" + "---|" * len(header),
        ]
        lines += ["| " + " | ".join(r) + " |" for r in rows] + [""]
    return "\n".join(lines)


def headline_html(summary: list[dict], differences: list[dict]) -> str:
    """The headline tables as HTML (the note, then one table per group)."""
    esc = html.escape
    parts = [f"<p class='note'>{esc(HEADER_NOTE)}</p>"]
    for heading, header, rows in _tables(summary, differences):
        head = "".join(f"<th>{esc(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>" for r in rows)
        parts.append(f"<h3>{esc(heading)}</h3><table><tr>{head}</tr>{body}</table>")
    return "".join(parts)


_TEXT = {"protocol", "world", "mode", "noise", "method", "a", "b"}


def _value(key: str, text: str):
    if key in _TEXT:
        return text
    if text == "":
        return math.nan
    return int(text) if key in ("networks", "epochs") else float(text)


def read_sweep_tables(directory: str | Path) -> tuple[list[dict], list[dict]]:
    """A sweep directory's ``summary.csv`` and ``differences.csv`` rows, typed."""
    out = []
    for name in ("summary.csv", "differences.csv"):
        with open(Path(directory) / name, newline="") as fh:
            out.append([{k: _value(k, v) for k, v in row.items()} for row in csv.DictReader(fh)])
    return out[0], out[1]


def sweep_dirs(dirs) -> list[Path]:
    """The sweep directories (with ``summary.csv`` and ``differences.csv``) among ``dirs``."""
    return [Path(d) for d in dirs
            if (Path(d) / "summary.csv").is_file() and (Path(d) / "differences.csv").is_file()]  # fmt: skip
