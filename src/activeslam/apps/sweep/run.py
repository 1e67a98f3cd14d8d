"""``activeslam sweep``: plan a spec, run its unfinished networks as Ray Tune trials, then
write the across-network tables (``networks.csv``, ``summary.csv``, ``differences.csv``,
``modes.csv``) and the headline table (``summary.md``)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

from activeslam.apps.sweep.plan import EvalRun, Network, plan_networks, plan_runs
from activeslam.apps.sweep.ray_runner import run_trials
from activeslam.apps.sweep.spec import SweepSpec, load_spec
from activeslam.apps.sweep.tables import write_tables
from activeslam.apps.sweep.trial import run_network
from activeslam.config import to_dict
from activeslam.report.across_networks import headline_markdown
from activeslam.rundir import RunLock

__all__ = ["SweepOutcome", "plan_sweep", "run_sweep"]


@dataclass(frozen=True)
class SweepOutcome:
    out: Path
    networks: int
    trials_run: int
    tables: dict[str, list[dict]]


def plan_sweep(spec: SweepSpec, out: Path) -> list[tuple[Network, list[EvalRun]]]:
    """Every network of ``spec`` with its evaluation runs."""
    return [(net, plan_runs(spec, net)) for net in plan_networks(spec, out)]


def interleaved(plan: list[tuple[Network, list[EvalRun]]]) -> list[tuple[Network, list[EvalRun]]]:
    """The plan in round-robin order over methods (det0, bayes0, det1, bayes1, ...), so a
    sweep stopped midway has results for every method."""
    by_method: dict[str, list] = {}
    for item in plan:
        by_method.setdefault(item[0].method, []).append(item)
    queues = list(by_method.values())
    return [q[i] for i in range(max(map(len, queues), default=0)) for q in queues if i < len(q)]


def _done(net: Network, runs: list[EvalRun], out: Path) -> bool:
    trained = net.train is None or (Path(net.checkpoint).parent / "metrics.json").is_file()
    return trained and all((r.directory(out, net) / "metrics.json").is_file() for r in runs)


def sweep_trial(item: tuple[Network, list[EvalRun], Path, Callable | None], report) -> None:
    """A Tune trial: one network (picklable, module level)."""
    network, runs, out, initializer = item
    if initializer is not None:
        initializer()
    run_network(network, runs, out, report)


def run_sweep(spec: str | Path, out: str | Path, *, cpus: int | None = None,
              address: str | None = None, verbose: int = 1,
              trial_initializer: Callable[[], None] | None = None) -> SweepOutcome:  # fmt: skip
    """Run (or resume) the sweep ``spec`` into ``out``: finished networks and runs are
    skipped, unfinished ones run as one Ray Tune trial per network.
    ``trial_initializer`` runs first in each trial (the CLI passes its allocator settings)."""
    parsed = load_spec(spec)
    with RunLock(out, "sweep") as locked:
        root = locked.resolve()
        (root / "spec.yaml").write_text(yaml.safe_dump(to_dict(parsed), sort_keys=False))
        plan = plan_sweep(parsed, root)
        todo = {net.name: (net, runs, root, trial_initializer)
                for net, runs in interleaved(plan) if not _done(net, runs, root)}  # fmt: skip
        run_trials(sweep_trial, todo, root, cpus=cpus, address=address, verbose=verbose)
        tables = write_tables(root, plan, parsed.method_pairs)
        title = f"Sweep {Path(str(spec)).stem}: {len(plan)} networks"
        md = headline_markdown(tables["summary"], tables["differences"], title)
        (root / "summary.md").write_text(md + "\n")
    return SweepOutcome(root, len(plan), len(todo), tables)
