"""The detection study's tables and figures in the report (``activeslam detect`` output).

A directory with a ``detection.md`` is a detection study; the report shows its tables
(AUROC per method, signal, shift and level, both directions labelled) and its two figures,
the ROC curves per level and the detection rate against SNR.
"""

from __future__ import annotations

import html
import shutil
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DetectionSection", "detection_sections", "markdown_tables_to_html"]

FIGURES = ("detection_roc.png", "detection_snr.png")


@dataclass(frozen=True)
class DetectionSection:
    directory: str
    markdown: str
    """``detection.md`` without its title."""
    figures: list[Path]
    """The figures, copied into the report's ``figures/``."""


def detection_sections(dirs, fig_dir: Path) -> list[DetectionSection]:
    """One section per detection study among ``dirs``, its figures copied to ``fig_dir``."""
    out = []
    for d in map(Path, dirs):
        md = d / "detection.md"
        if not md.is_file():
            continue
        figs = []
        for name in FIGURES:
            src = d / "figures" / name
            if src.is_file():
                fig_dir.mkdir(parents=True, exist_ok=True)
                figs.append(Path(shutil.copy2(src, fig_dir / f"{d.name}_{name}")))
        body = md.read_text().split("\n", 1)[1].strip() if "\n" in md.read_text() else ""
        out.append(DetectionSection(str(d), body, figs))
    return out


def _row(line: str, tag: str) -> str:
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    return "<tr>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in cells) + "</tr>"


def markdown_tables_to_html(md: str) -> str:
    """The headings, paragraphs and pipe tables of ``md`` as HTML."""
    parts, table = [], []
    for line in md.splitlines() + [""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            rows = [_row(table[0], "th")] + [_row(x, "td") for x in table[2:]]
            parts.append("<table>" + "".join(rows) + "</table>")
            table = []
        if line.startswith("#"):
            level = min(6, len(line) - len(line.lstrip("#")) + 1)
            parts.append(f"<h{level}>{html.escape(line.lstrip('#').strip())}</h{level}>")
        elif line.strip():
            parts.append(f"<p class='note'>{html.escape(line)}</p>")
    return "".join(parts)
