"""``activeslam report DIR [DIR ...] --out DIR``: tables, figures, one HTML page and a Markdown file.

Writes into OUT: ``report.html`` (self-contained: figures embedded as base64 PNG),
``report.md`` (figures linked as PNG files next to it), ``tables/<noise>.md`` and
``tables/<noise>.csv``, ``figures/*.png|svg`` and ``metrics.json`` (what went in).
A sweep directory among the inputs (``activeslam sweep``) puts its headline tables, with
the network as the unit of every interval, first
(:mod:`activeslam.report.across_networks`).
"""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import time
from dataclasses import dataclass
from pathlib import Path

from activeslam.report import figures as F
from activeslam.report.across_networks import (
    headline_html,
    headline_markdown,
    read_sweep_tables,
    sweep_dirs,
)
from activeslam.report.collect import EvalRun, TrainRun, collect
from activeslam.report.detection import (
    DetectionSection,
    detection_sections,
    markdown_tables_to_html,
)
from activeslam.report.tables import Table, baseline_rows, thesis_table
from activeslam.report.thesis_reference import comparison_table

__all__ = ["build_report"]

_CSS = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
    "table{border-collapse:collapse;margin:1em 0;font-size:13px}"
    "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
    "caption{font-weight:bold;text-align:left;padding:4px}img{max-width:100%}"
    ".note{color:#555;font-size:13px}"
)
_NOISES = ("gaussian", "fgsm", "pgd", "stealth")

Figures = list[tuple[str, list[Path]]]
"""(heading, PNG files) per figure section."""


@dataclass
class _Page:
    """What the Markdown and the HTML page show, in order."""

    title: str
    notes: list[str]
    runs: list[str]
    tables: list[Table]
    """Ours (one per noise), then ours against the thesis's."""
    baselines: list[tuple[str, str]]
    """(agent, clean return and collisions) when the runs are baselines only."""
    figures: Figures
    sweeps: list[tuple[str, list[dict], list[dict]]] = dataclasses.field(default_factory=list)
    """(directory, summary rows, difference rows) of each sweep: the headline tables."""
    detections: list[DetectionSection] = dataclasses.field(default_factory=list)
    """Each detection study's tables and figures (``activeslam detect``)."""


def build_report(
    dirs, out: str | Path, *, title: str = "activeslam robustness report", notes=()
) -> Path:
    """Build the report from evaluation/training ``dirs`` into ``out``; returns ``report.html``."""
    out = Path(out)
    evals, trains = collect(dirs)
    tables, versus = _write_tables(evals, out / "tables")
    figs = _figures(evals, trains, out / "figures")
    baselines_only = not tables and any(r.noise == "none" for r in evals)
    page = _Page(
        title=title,
        notes=_notes(list(notes), evals, versus),
        runs=_runs_text(evals, trains),
        tables=tables + versus,
        baselines=[(r.agent, _base_line(r)) for r in evals] if baselines_only else [],
        figures=figs,
        sweeps=[(str(d), *read_sweep_tables(d)) for d in sweep_dirs(dirs)],
        detections=detection_sections(dirs, out / "figures"),
    )
    (out / "report.md").write_text(_markdown(page, out))
    (out / "report.html").write_text(_html(page))
    _write_index(out, evals, trains, tables, versus, figs)
    return out / "report.html"


def _write_tables(evals: list[EvalRun], tab_dir: Path) -> tuple[list[Table], list[Table]]:
    """Ours (a table per noise evaluated, with the baseline rows) and ours against the
    thesis's Tables 4.1/4.2, each written as ``<noise>[_vs_thesis].md`` and ``.csv``."""
    tab_dir.mkdir(parents=True, exist_ok=True)
    tables = []
    for noise in (n for n in _NOISES if any(r.noise == n for r in evals)):
        t = thesis_table(evals, noise)
        t.rows += baseline_rows(evals, t.columns)
        tables.append(t)
    versus = [c for c in map(comparison_table, tables) if c is not None]
    for t, stem in [(t, t.noise) for t in tables] + [(c, f"{c.noise}_vs_thesis") for c in versus]:
        (tab_dir / f"{stem}.md").write_text(f"### {t.title}\n\n{t.markdown()}\n")
        t.write_csv(tab_dir / f"{stem}.csv")
    return tables, versus


def _figures(evals: list[EvalRun], trains: list[TrainRun], fig_dir: Path) -> Figures:
    """Draw the figures (PNG and SVG); the sections that have one, with their PNGs."""
    figs: Figures = []
    if trains:
        figs.append(("Training curves", F.training_curves(trains, fig_dir)))
    if any(sum(t.method == m for t in trains) > 1 for m in {t.method for t in trains}):
        figs.append(("Learning curves across training seeds", F.learning_curves(trains, fig_dir)))
    if not evals:
        return [(h, [p for p in ps if p.suffix == ".png"]) for h, ps in figs if ps]
    for noise in (n for n in _NOISES if any(r.noise == n for r in evals)):
        figs.append((f"Epoch return per level, {noise}", F.reward_per_level(evals, noise, fig_dir)))
    figs.append(("Action variance vs SNR", F.variance_vs_snr(evals, fig_dir)))
    figs.append(("Reward vs SNR", F.reward_vs_snr(evals, fig_dir)))
    figs.append(("What the agent saw", F.frames(evals, fig_dir)))
    figs.append(("Map and trajectory: clean vs noisy epoch", F.trajectories(evals, fig_dir)))
    return [(h, [p for p in ps if p.suffix == ".png"]) for h, ps in figs if ps]


def _runs_text(evals: list[EvalRun], trains: list[TrainRun]) -> list[str]:
    return [
        f"{r.agent} / {r.noise} / seed {r.seed}: {r.result.epochs} epochs x "
        f"{r.result.epoch_steps} steps ({r.path})"
        for r in evals
    ] + [f"training run {t.agent}: {t.path}" for t in trains]


def _notes(notes: list[str], evals: list[EvalRun], versus: list[Table]) -> list[str]:
    """The caller's notes, then what the reader needs to read the tables."""
    short = {r.result.epoch_steps for r in evals} - {1500}
    if short:
        notes.append(
            f"Epochs of {sorted(short)} steps, shorter than the thesis's 1500: returns are not "
            "comparable with Tables 4.1/4.2 in scale."
        )
    notes.append(
        "Cells: one seed: value, Avg with the 95% t-interval over epochs [lo, hi]; several "
        "seeds: mean over seeds ± half-width of the 95% t-interval over seeds. Baseline rows "
        "(random, forward, frontier) are clean runs repeated in every column: they do not see "
        "the depth frame."
    )
    if versus:
        notes.append(
            "The thesis's tables are single runs in Gazebo with its own reward scale: compare "
            "the shapes (the last column: the change in % between the two levels it names, "
            "the first and last that both tables have), not the values."
        )
    return notes


def _markdown(page: _Page, out: Path) -> str:
    """``report.md``: figures linked relative to ``out``."""
    md = [f"# {page.title}", "", f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')}.", ""]
    md += [f"> {n}" for n in page.notes] + [""]
    for directory, summary, differences in page.sweeps:
        title = f"Across networks: sweep {directory}"
        md += [headline_markdown(summary, differences, title, depth=2), ""]
    for det in page.detections:
        md += [f"## Detection: {det.directory}", "", det.markdown.replace("\n### ", "\n#### "), ""]
        md += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in det.figures] + [""]
    md += ["## Runs", ""] + [f"- {x}" for x in page.runs] + [""]
    for t in page.tables:
        md += [f"## {t.title}", "", t.markdown(), ""]
    if page.baselines:
        md += ["## Baselines", "", *[f"- {agent}: {line}" for agent, line in page.baselines], ""]
    for heading, pngs in page.figures:
        md += [f"## {heading}", ""]
        md += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in pngs] + [""]
    return "\n".join(md)


def _html(page: _Page) -> str:
    """``report.html``: self-contained, the figures embedded as base64 PNG."""
    esc = html.escape
    parts = [f"<h1>{esc(page.title)}</h1>"]
    parts += [f"<p class='note'>{esc(n)}</p>" for n in page.notes]
    for directory, summary, differences in page.sweeps:
        parts.append(f"<h2>Across networks: sweep {esc(directory)}</h2>")
        parts.append(headline_html(summary, differences))
    for det in page.detections:
        parts.append(f"<h2>Detection: {esc(det.directory)}</h2>")
        parts.append(markdown_tables_to_html(det.markdown))
        parts += [_img(p) for p in det.figures]
    parts.append("<h2>Runs</h2><ul>" + "".join(f"<li>{esc(x)}</li>" for x in page.runs) + "</ul>")
    for t in page.tables:
        parts.append(f"<h2>{esc(t.title)}</h2>{t.html()}")
    if page.baselines:
        items = "".join(f"<li>{esc(agent)}: {esc(line)}</li>" for agent, line in page.baselines)
        parts.append(f"<h2>Baselines</h2><ul>{items}</ul>")
    for heading, pngs in page.figures:
        parts.append(f"<h2>{esc(heading)}</h2>")
        parts += [_img(p) for p in pngs]
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{esc(page.title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
    )


def _img(p: Path) -> str:
    b64 = base64.b64encode(p.read_bytes()).decode()
    return f"<p><img alt='{p.stem}' src='data:image/png;base64,{b64}'></p>"


def _write_index(out: Path, evals: list[EvalRun], trains: list[TrainRun], tables: list[Table],
                 versus: list[Table], figs: Figures) -> None:  # fmt: skip
    """``metrics.json``: the inputs and the files written."""
    index = {
        "kind": "activeslam-report",
        "inputs": [str(r.path) for r in evals] + [str(t.path) for t in trains],
        "tables": {t.noise: f"tables/{t.noise}.md" for t in tables},
        "thesis_comparisons": {c.noise: f"tables/{c.noise}_vs_thesis.md" for c in versus},
        "figures": [p.relative_to(out).as_posix() for _, ps in figs for p in ps],
        "html": "report.html",
        "markdown": "report.md",
    }
    (out / "metrics.json").write_text(json.dumps(index, indent=2))


def _base_line(r: EvalRun) -> str:
    s = r.level("clean")
    if s is None:
        return "-"
    return (
        f"epoch return {s.return_.mean:.1f} (max {s.return_.max:.1f}), "
        f"collisions {s.collisions.mean:.2f}"
    )
