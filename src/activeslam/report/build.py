"""``activeslam report DIR [DIR ...] --out DIR``: tables, figures, one HTML page and a Markdown file.

Writes into OUT: ``report.html`` (self-contained: figures embedded as base64 PNG),
``report.md`` (figures linked as PNG files next to it), ``tables/<noise>.md`` and
``tables/<noise>.csv``, ``figures/*.png|svg`` and ``metrics.json`` (what went in).
"""

from __future__ import annotations

import base64
import html
import json
import time
from pathlib import Path

from activeslam.report import figures as F
from activeslam.report.collect import collect
from activeslam.report.tables import baseline_rows, thesis_table
from activeslam.report.thesis_reference import comparison_table

__all__ = ["build_report"]

_CSS = (
    "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}"
    "table{border-collapse:collapse;margin:1em 0;font-size:13px}"
    "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
    "caption{font-weight:bold;text-align:left;padding:4px}img{max-width:100%}"
    ".note{color:#555;font-size:13px}"
)


def build_report(
    dirs, out: str | Path, *, title: str = "activeslam robustness report", notes=()
) -> Path:
    """Build the report from evaluation/training ``dirs`` into ``out``; returns ``report.html``."""
    out = Path(out)
    fig_dir = out / "figures"
    tab_dir = out / "tables"
    tab_dir.mkdir(parents=True, exist_ok=True)
    evals, trains = collect(dirs)
    noises = [n for n in ("gaussian", "fgsm", "pgd", "stealth") if any(r.noise == n for r in evals)]
    tables = []
    for noise in noises:
        t = thesis_table(evals, noise)
        t.rows += baseline_rows(evals, t.columns)
        tables.append(t)
        (tab_dir / f"{noise}.md").write_text(f"### {t.title}\n\n{t.markdown()}\n")
        t.write_csv(tab_dir / f"{noise}.csv")
    versus = [c for c in map(comparison_table, tables) if c is not None]
    for c in versus:
        (tab_dir / f"{c.noise}_vs_thesis.md").write_text(f"### {c.title}\n\n{c.markdown()}\n")
        c.write_csv(tab_dir / f"{c.noise}_vs_thesis.csv")
    baselines_only = not noises and any(r.noise == "none" for r in evals)
    figs: list[tuple[str, list[Path]]] = []
    if trains:
        figs.append(("Training curves", F.training_curves(trains, fig_dir)))
    for noise in noises:
        figs.append((f"Epoch return per level, {noise}", F.reward_per_level(evals, noise, fig_dir)))
    figs.append(("Action variance vs SNR", F.variance_vs_snr(evals, fig_dir)))
    figs.append(("Reward vs SNR", F.reward_vs_snr(evals, fig_dir)))
    figs.append(("What the agent saw", F.frames(evals, fig_dir)))
    figs.append(("Map and trajectory: clean vs noisy epoch", F.trajectories(evals, fig_dir)))
    figs = [(h, [p for p in ps if p.suffix == ".png"]) for h, ps in figs if ps]

    runs_txt = [
        f"{r.agent} / {r.noise} / seed {r.seed}: {r.metrics['config']['epochs']} epochs x "
        f"{r.metrics['config']['epoch_steps']} steps ({r.path})"
        for r in evals
    ] + [f"training run {t.agent}: {t.path}" for t in trains]
    notes = list(notes)
    short = {r.metrics["config"]["epoch_steps"] for r in evals} - {1500}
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

    # Markdown
    md = [f"# {title}", "", f"Generated {time.strftime('%Y-%m-%d %H:%M:%S')}.", ""]
    md += [f"> {n}" for n in notes] + [""]
    md += ["## Runs", ""] + [f"- {x}" for x in runs_txt] + [""]
    for t in tables + versus:
        md += [f"## {t.title}", "", t.markdown(), ""]
    if baselines_only:
        md += ["## Baselines", "", *[f"- {r.agent}: {_base_line(r)}" for r in evals], ""]
    for heading, pngs in figs:
        md += [f"## {heading}", ""]
        md += [f"![{p.stem}]({p.relative_to(out).as_posix()})" for p in pngs] + [""]
    (out / "report.md").write_text("\n".join(md))

    # HTML
    parts = [f"<h1>{html.escape(title)}</h1>"]
    parts += [f"<p class='note'>{html.escape(n)}</p>" for n in notes]
    parts.append(
        "<h2>Runs</h2><ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in runs_txt) + "</ul>"
    )
    for t in tables + versus:
        parts.append(f"<h2>{html.escape(t.title)}</h2>{t.html()}")
    if baselines_only:
        parts.append("<h2>Baselines</h2><ul>" + "".join(
            f"<li>{html.escape(r.agent)}: {html.escape(_base_line(r))}</li>" for r in evals) + "</ul>")  # fmt: skip
    for heading, pngs in figs:
        parts.append(f"<h2>{html.escape(heading)}</h2>")
        for p in pngs:
            b64 = base64.b64encode(p.read_bytes()).decode()
            parts.append(f"<p><img alt='{p.stem}' src='data:image/png;base64,{b64}'></p>")
    page = (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
    )
    (out / "report.html").write_text(page)
    (out / "metrics.json").write_text(
        json.dumps(
            {
                "kind": "activeslam-report",
                "inputs": [str(r.path) for r in evals] + [str(t.path) for t in trains],
                "tables": {t.noise: f"tables/{t.noise}.md" for t in tables},
                "thesis_comparisons": {c.noise: f"tables/{c.noise}_vs_thesis.md" for c in versus},
                "figures": [p.relative_to(out).as_posix() for _, ps in figs for p in ps],
                "html": "report.html",
                "markdown": "report.md",
            },
            indent=2,
        )
    )
    return out / "report.html"


def _base_line(r) -> str:
    s = r.level("clean")
    if s is None:
        return "-"
    return (
        f"epoch return {s['return']['mean']:.1f} (max {s['return']['max']:.1f}), "
        f"collisions {s['collisions']['mean']:.2f}"
    )
