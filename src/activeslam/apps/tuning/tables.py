"""The search's tables: every trial of every objective (``tuning.csv``) and a Markdown
summary (``tuning.md``) that states, per objective, whether any configuration learns.

"Learns" means: the best trial that reached the full budget scores a higher greedy return
than forward-only driving (the ``forward`` baseline) under the very evaluation that scores
the trials (:attr:`TuneSpec.evaluate`: protocol, epochs, steps, robots, seed). Forward-only
is the floor the issue sets: a policy that never turns earns +2 per straight step until it
crashes, so a network below it has learned less than "go straight".
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from pathlib import Path

from activeslam.apps.tuning.spec import TuneSpec
from activeslam.robustness.networks import paired_difference

__all__ = ["forward_reference", "objective_pairs", "tuning_markdown", "write_tuning_tables"]


def forward_reference(spec: TuneSpec, out: Path) -> float:
    """Forward-only's mean clean return under the trials' evaluation, stored in
    ``OUT/reference/forward.json`` (computed once)."""
    path = Path(out) / "reference" / "forward.json"
    if path.is_file():
        return float(json.loads(path.read_text())["return_mean"])
    from activeslam.apps.evaluation import evaluate

    e = spec.evaluate
    level = evaluate("forward", spec.eval_config()).levels[0]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"return_mean": level.return_.mean,
                                "ci95": list(level.return_.ci95),
                                "collisions_mean": level.collisions.mean,
                                "evaluate": json.loads(json.dumps(vars(e)))}, indent=1))  # fmt: skip
    return float(level.return_.mean)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def _table(rows: list[dict], columns: list[str]) -> list[str]:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in columns) + " |" for r in rows]
    return lines


def _verdict(objective: str, rows: list[dict], spec: TuneSpec, forward: float) -> str:
    done = [r for r in rows if r["steps"] == spec.max_steps and math.isfinite(r["final_return"])]
    diverged = sum(1 for r in rows if r.get("status") == "diverged")
    unscored = sum(1 for r in rows if r["steps"] == 0 and r.get("status") != "diverged")
    state = f"{len(rows)} of {spec.trials} trials started, {len(done)} at {spec.max_steps} steps"
    if diverged:
        state += f", {diverged} diverged"
    if unscored:
        state += f", {unscored} not yet scored (running, pending or failed)"
    if not done:
        return f"- `{objective}`: {state}; none has reached the full budget yet."
    best = max(done, key=lambda r: r["final_return"])
    beats = best["final_return"] > forward
    what = (
        "learns with these settings: its best configuration beats forward-only"
        if beats
        else "does not learn in this space: no configuration beats forward-only"
    )
    partial = "" if len(rows) >= spec.trials and not unscored else " (search unfinished)"
    return (
        f"- `{objective}` {what}{partial}: best trial `{best['trial']}` "
        f"{best['final_return']:.0f} against forward-only {forward:.0f} ({state})."
    )


def _first_rung_scores(rows: list[dict], spec: TuneSpec) -> dict[tuple, float]:
    """Each configuration's finite return at the first rung, keyed by its sampled values."""
    rung = f"return@{spec.grace_steps}"
    scores = {tuple(r.get(p) for p in spec.space): r.get(rung, math.nan) for r in rows}
    numbers = {k: float(v) for k, v in scores.items() if isinstance(v, int | float)}
    return {k: v for k, v in numbers.items() if math.isfinite(v)}


def objective_pairs(rows: dict[str, list[dict]], spec: TuneSpec) -> list[dict]:
    """Each pair of objectives on the configurations both scored at the first rung.

    The seeded sampler draws the same configurations for every objective, so the
    objectives can be compared configuration by configuration: the mean of a - b with
    its paired t interval and sign-flip p (:func:`paired_difference`), and how often a
    scored higher.
    """
    if not spec.space:
        return []
    scores = {o: _first_rung_scores(rows.get(o, []), spec) for o in spec.objectives}
    pairs = []
    for a, b in itertools.combinations(spec.objectives, 2):
        shared = [k for k in scores[a] if k in scores[b]]
        if len(shared) < 2:
            continue
        x, y = [scores[a][k] for k in shared], [scores[b][k] for k in shared]
        d = paired_difference(x, y)
        pairs.append({"a": a, "b": b, "configurations": d.n_networks,
                      "difference": d.difference, "ci95": d.ci95, "p": d.p_permutation,
                      "a_higher": sum(u > v for u, v in zip(x, y, strict=True))})  # fmt: skip
    return pairs


def _pairs_section(rows: dict[str, list[dict]], spec: TuneSpec) -> list[str]:
    pairs = objective_pairs(rows, spec)
    if not pairs:
        return []
    lines = ["## Objectives compared on the same configurations", "",
             f"Return at {spec.grace_steps} steps (the first rung), paired on "
             "the configuration: mean of a - b with its 95 % paired t interval, the "
             "sign-flip permutation p, and on how many configurations a scored higher.", "",
             "| a | b | configurations | a - b [95 % CI] | p | a higher |", "|---|---|---|---|---|---|"]  # fmt: skip
    for q in pairs:
        lo, hi = q["ci95"]
        lines.append(f"| `{q['a']}` | `{q['b']}` | {q['configurations']} | "
                     f"{q['difference']:+.0f} [{lo:+.0f}, {hi:+.0f}] | {q['p']:.2g} | "
                     f"{q['a_higher']} of {q['configurations']} |")  # fmt: skip
    return [*lines, ""]


def tuning_markdown(rows: dict[str, list[dict]], spec: TuneSpec, forward: float) -> str:
    """``tuning.md``: the verdicts, the objectives paired on configurations, then every
    trial of each objective, best first."""
    e = spec.evaluate
    lines = ["# Hyperparameter search: can the thesis's objectives learn?", "",
             f"Each trial trains one sampled configuration on `{spec.train.world}` up to "
             f"{spec.max_steps} steps and is scored after every {spec.report_every} by a "
             f"greedy protocol-{e.protocol} evaluation ({e.epochs} robot-epochs of "
             f"{e.epoch_steps} steps, seed {e.seed}); ASHA (grace {spec.grace_steps}, "
             f"reduction factor {spec.reduction_factor:g}) stops the trials behind. "
             f"Forward-only driving scores {forward:.0f} under the same evaluation.", ""]  # fmt: skip
    lines += [_verdict(o, rows.get(o, []), spec, forward) for o in spec.objectives] + [""]
    lines += _pairs_section(rows, spec)
    for objective in spec.objectives:
        table = rows.get(objective, [])
        if table:
            columns = [c for c in table[0] if c != "objective"]
            lines += [f"## `{objective}`", "", *_table(table, columns), ""]
    return "\n".join(lines)


def write_tuning_tables(out: Path, spec: TuneSpec, rows: dict[str, list[dict]],
                        forward: float, dest: Path | None = None) -> None:  # fmt: skip
    """``tuning.csv`` (all trials, every objective) and ``tuning.md`` into ``dest`` (default
    ``out``)."""
    dest = Path(dest or out)
    dest.mkdir(parents=True, exist_ok=True)
    flat = [r for o in spec.objectives for r in rows.get(o, [])]
    columns = list(dict.fromkeys(k for r in flat for k in r))
    with open(dest / "tuning.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        w.writerows({k: _fmt(r.get(k, "")) for k in columns} for r in flat)
    (dest / "tuning.md").write_text(tuning_markdown(rows, spec, forward))
