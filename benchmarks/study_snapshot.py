"""Commit-sized snapshot of a running or finished sweep: its tables and each finished run's
records, so results are kept as they come (issue: commit each network's results).

Writes ``docs/results/networks.csv`` (``--networks-csv``) and, into ``--dest`` (default
``docs/results/study``), ``summary.csv``, ``differences.csv`` and ``summary.md`` over the
runs finished so far, and for every
finished run its ``metrics.json`` and ``epochs.json`` under ``runs/`` (the per-frame
arrays stay in the sweep directory). Copying ``DEST/runs/`` back into ``SWEEP/runs/``
lets a fresh checkout's sweep skip those runs (it skips a run whose ``metrics.json``
exists). Every network the sweep trained to its full budget is exported to the package's
zoo (``models/zoo/<method>/seed<k>``, as ``benchmarks/zoo.py`` does), where a fresh
checkout's sweep finds it instead of training it again. It only reads the sweep
directory, so it may run while the sweep does.

    python benchmarks/study_snapshot.py --spec study --sweep runs/study
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from activeslam.apps.sweep import load_spec, plan_sweep
from activeslam.apps.sweep.tables import write_tables
from activeslam.report.across_networks import headline_markdown

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from zoo import ZOO_STEPS, ZOO_WORLD, export_run  # noqa: E402


def copy_records(sweep: Path, dest: Path) -> int:
    """Copy every finished run's ``metrics.json`` and ``epochs.json``; their number."""
    n = 0
    for metrics in sorted(sweep.glob("runs/*/*/*/metrics.json")):
        target = dest / metrics.parent.relative_to(sweep)
        target.mkdir(parents=True, exist_ok=True)
        for name in ("metrics.json", "epochs.json"):
            shutil.copy(metrics.parent / name, target / name)
        n += 1
    return n


def _zoo_standard(cfg) -> bool:
    """Trained as every zoo network is: ``ZOO_STEPS`` on ``ZOO_WORLD`` alone."""
    return cfg.steps == ZOO_STEPS and cfg.world == ZOO_WORLD and cfg.worlds is None


def export_trained(plan, spec: str, sweep: Path) -> list[str]:
    """Export each network the sweep trained to its full budget, at the zoo's standard, to
    the zoo (once)."""
    command = f"activeslam sweep {spec} --out {sweep}"
    out = []
    for net, _ in plan:
        if net.train is None or not _zoo_standard(net.train):
            continue
        run = Path(net.checkpoint).parent
        if export_run(net.method, net.seed, run, net.train.steps, command) is not None:
            out.append(net.name)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--spec", default="study")
    p.add_argument("--sweep", default="runs/study", help="the sweep directory")
    p.add_argument("--dest", default=str(ROOT / "docs/results/study"))
    p.add_argument("--networks-csv", default=str(ROOT / "docs/results/networks.csv"))
    args = p.parse_args()
    spec, sweep, dest = load_spec(args.spec), Path(args.sweep).resolve(), Path(args.dest)
    dest.mkdir(parents=True, exist_ok=True)
    plan = plan_sweep(spec, sweep)
    tables = write_tables(sweep, plan, spec.method_pairs, dest=dest)
    (dest / "networks.csv").replace(args.networks_csv)
    runs = copy_records(sweep, dest)
    exported = export_trained(plan, args.spec, sweep) if spec.train.zoo else []
    nets = sorted({r["network"] for r in tables["networks"]})
    title = f"Sweep {args.spec} (snapshot: {len(nets)} of {len(plan)} networks with results)"
    (dest / "summary.md").write_text(
        headline_markdown(tables["summary"], tables["differences"], title) + "\n"
    )
    print(json.dumps({"networks_with_results": nets, "finished_runs": runs,
                      "rows": len(tables["networks"]), "exported": exported, "dest": str(dest)}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
