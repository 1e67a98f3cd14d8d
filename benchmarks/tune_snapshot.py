"""Commit-sized snapshot of a running or finished search (``activeslam tune``): every trial
scored so far, and each objective's verdict against forward-only driving.

Writes ``tuning.csv`` and ``tuning.md`` into ``--dest`` (default ``docs/results``) from the
trial directories under ``--search`` (their ``params.json`` and ``evals.json``), and each
trial's files under ``DEST/tuning/<objective>/<trial>/`` (and a finished objective's
``best.yaml`` under ``DEST/tuning/<objective>/``) so that a fresh checkout keeps the
scores. It only reads the search directory (and evaluates forward-only once, stored
in ``SEARCH/reference/forward.json``), so it may run while the search does.

    python benchmarks/tune_snapshot.py --spec objectives --search runs/tune
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from activeslam.apps.tuning import load_tune_spec
from activeslam.apps.tuning.run import trial_rows
from activeslam.apps.tuning.tables import forward_reference, write_tuning_tables

ROOT = Path(__file__).resolve().parents[1]


def copy_trials(search: Path, dest: Path) -> int:
    """Copy each trial's ``params.json``, ``evals.json`` and ``diverged.json``, and each
    finished objective's ``best.yaml``; the number of trials."""
    n = 0
    for params in sorted(search.glob("*/trials/*/params.json")):
        trial = params.parent
        target = dest / trial.parent.parent.name / trial.name
        target.mkdir(parents=True, exist_ok=True)
        for name in ("params.json", "evals.json", "diverged.json"):
            if (trial / name).is_file():
                shutil.copy(trial / name, target / name)
        n += 1
    for best in sorted(search.glob("*/best.yaml")):
        (dest / best.parent.name).mkdir(parents=True, exist_ok=True)
        shutil.copy(best, dest / best.parent.name / "best.yaml")
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="objectives")
    ap.add_argument("--search", type=Path, default=ROOT / "runs" / "tune")
    ap.add_argument("--dest", type=Path, default=ROOT / "docs" / "results")
    args = ap.parse_args(argv)
    spec = load_tune_spec(args.spec)
    rows = {o: trial_rows(args.search, spec, o) for o in spec.objectives}
    forward = forward_reference(spec, args.search)
    write_tuning_tables(args.search, spec, rows, forward, dest=args.dest)
    n = copy_trials(args.search, args.dest / "tuning")
    print(json.dumps({"trials": {o: len(r) for o, r in rows.items()}, "copied": n,
                      "forward_return": forward, "dest": str(args.dest)}))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
