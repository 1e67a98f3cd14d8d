"""``activeslam tune``: one ASHA search per objective on Ray Tune, then the table of all
trials and the best configuration of each objective."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path

import yaml

from activeslam.apps.sweep.ray_runner import fit
from activeslam.apps.tuning.spec import TuneSpec, load_tune_spec
from activeslam.apps.tuning.tables import forward_reference, write_tuning_tables
from activeslam.apps.tuning.trial import SearchSetup, nested, search_trial
from activeslam.config import to_dict
from activeslam.errors import ConfigError
from activeslam.rundir import RunLock

__all__ = ["run_tune", "trial_rows"]


def _space(tune, spec: TuneSpec) -> dict:
    """Tune's sampling functions for the spec's distributions."""
    make = {"choice": lambda a: tune.choice(a), "uniform": lambda a: tune.uniform(*a),
            "loguniform": lambda a: tune.loguniform(*a), "randint": lambda a: tune.randint(*a)}  # fmt: skip
    return {path: make[kind](args) for path, d in spec.space.items() for kind, args in d.items()}


def _search(spec: TuneSpec, objective: str, setup: SearchSetup, **ray_options) -> None:
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.basic_variant import BasicVariantGenerator

    scheduler = ASHAScheduler(time_attr="steps", metric="eval_return", mode="max",
                              max_t=spec.max_steps, grace_period=spec.grace_steps,
                              reduction_factor=spec.reduction_factor)  # fmt: skip
    fit(tune.with_parameters(search_trial, setup=setup),
        {"objective": objective, **_space(tune, spec)}, setup.out, f"tune-{objective}",
        tune_config={"scheduler": scheduler, "num_samples": spec.trials,
                     "search_alg": BasicVariantGenerator(random_state=spec.seed)},
        **ray_options)  # fmt: skip


def trial_rows(out: Path, spec: TuneSpec, objective: str) -> list[dict]:
    """One row per trial of ``objective``: its parameters and its score at each budget,
    best final score first (trials stopped early after those that reached the end)."""
    rows = []
    for d in sorted((out / objective / "trials").glob("*")):
        if not (d / "params.json").is_file():
            continue
        params = json.loads((d / "params.json").read_text())
        evals = json.loads((d / "evals.json").read_text()) if (d / "evals.json").is_file() else {}
        row = {"objective": objective, "trial": d.name,
               **{k: v for k, v in params.items() if k != "objective"}}  # fmt: skip
        row |= {f"return@{b}": evals.get(str(b), math.nan) for b in spec.budgets}
        reached = [b for b in spec.budgets if str(b) in evals]
        row["steps"] = max(reached, default=0)
        row["final_return"] = evals[str(row["steps"])] if reached else math.nan
        row |= _status(d, bool(reached))
        rows.append(row)
    return sorted(rows, key=lambda r: (-r["steps"], -_finite(r["final_return"])))


def _status(d: Path, scored: bool) -> dict:
    """``status`` (diverged / scored / unscored) and ``diverged_at`` (its log's last step)."""
    if (d / "diverged.json").is_file():
        return {"status": "diverged",
                "diverged_at": json.loads((d / "diverged.json").read_text())["steps"]}  # fmt: skip
    return {"status": "scored" if scored else "unscored", "diverged_at": math.nan}


def _finite(x: float) -> float:
    return x if math.isfinite(x) else -math.inf


def _write(out: Path, rows: list[dict], max_steps: int) -> None:
    """``trials.csv``, and ``best.yaml`` if a trial scored at ``max_steps`` (else none: a
    ``best.yaml`` left by an earlier rule or search is removed)."""
    (out / "best.yaml").unlink(missing_ok=True)
    if not rows:
        return
    with open(out / "trials.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    done = [r for r in rows if r["steps"] == max_steps and math.isfinite(r["final_return"])]
    if not done:
        return
    best = done[0]  # rows come best first among the full-budget trials
    params = {k: v for k, v in best.items() if "." in k}
    (out / "best.yaml").write_text(yaml.safe_dump({
        "objective": best["objective"], "trial": best["trial"], "steps": best["steps"],
        "final_return": float(best["final_return"]),
        "overrides": nested({**params, "a2c.objective": best["objective"]}),
    }, sort_keys=False))  # fmt: skip


def _selected(spec: TuneSpec, objectives: Sequence[str] | None) -> tuple[str, ...]:
    """The objectives to search: ``objectives`` (checked against the spec's), or all."""
    if objectives is None:
        return spec.objectives
    if not objectives:
        raise ConfigError(f"--objectives: empty; the spec's: {list(spec.objectives)}")
    bad = [o for o in objectives if o not in spec.objectives]
    if bad:
        raise ConfigError(f"--objectives: unknown {bad}; the spec's: {list(spec.objectives)}")
    return tuple(objectives)


def run_tune(spec: str | Path, out: str | Path, *, cpus: int | None = None,
             address: str | None = None, verbose: int = 1,
             trial_initializer: Callable[[], None] | None = None,
             objectives: Sequence[str] | None = None) -> dict[str, list[dict]]:  # fmt: skip
    """Run (or resume) the search of every objective (or of ``objectives``, a subset of the
    spec's); write ``OUT/<objective>/trials.csv`` (all trials) and ``best.yaml`` (the best
    trial that reached the full budget, as training overrides), then ``OUT/tuning.csv`` and
    ``OUT/tuning.md`` (every objective with trials in OUT, with its verdict against
    forward-only driving). Returns the rows by objective."""
    parsed = load_tune_spec(spec)
    searched = _selected(parsed, objectives)
    with RunLock(out, "tune") as locked:
        root = locked.resolve()
        (root / "spec.yaml").write_text(yaml.safe_dump(to_dict(parsed), sort_keys=False))
        setup = SearchSetup(parsed, root, trial_initializer)
        tables = {}
        for objective in parsed.objectives:
            if objective in searched:
                _search(parsed, objective, setup, cpus=cpus, address=address, verbose=verbose)
            tables[objective] = trial_rows(root, parsed, objective)
            _write(root / objective, tables[objective], parsed.max_steps)
        write_tuning_tables(root, parsed, tables, forward_reference(parsed, root))
    return tables
