"""``activeslam benchmark``: every policy on the same episodes of a world suite.

Episode k of ``suite.episodes(N, seed)`` is one world and one spawn seed; every policy
(and every network of a learned policy) runs it from the same start pose for ``steps``
steps (:mod:`.episode`). Finished episodes are stored one JSON each
(:mod:`.store`) and skipped on a rerun; the tables (:mod:`.tables`), ``coverage.png``
(:mod:`.figures`) and ``maps/<policy>.png`` (episode 0, network 0) are written at the end.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from activeslam.apps.benchmark.episode import COVERAGE_EVERY, episode_world, run_episode
from activeslam.apps.benchmark.figures import coverage_figure
from activeslam.apps.benchmark.metrics import episode_metrics
from activeslam.apps.benchmark.policies import (
    BenchPolicy,
    make_policy,
    network_camera,
    parse_policies,
)
from activeslam.apps.benchmark.store import (
    episode_key,
    load_record,
    make_record,
    record_path,
    save_record,
)
from activeslam.apps.benchmark.tables import (
    episode_rows,
    summary_rows,
    write_csv,
    write_markdown,
)
from activeslam.errors import ConfigError, ResultError
from activeslam.world.suite import Episode, Suite, parse_suite

__all__ = ["BenchmarkOutcome", "run_benchmark"]


@dataclass(frozen=True)
class BenchmarkOutcome:
    """What a benchmark wrote: its runs (all, and run now), summary rows and files."""

    out: Path
    runs: int
    ran: int
    summary: list[dict]
    files: dict[str, Path]


@dataclass(frozen=True)
class _Task:
    """One run: a policy's network ``unit`` on one episode."""

    policy: BenchPolicy
    unit: int
    episode: Episode
    path: Path
    key: dict
    picture: Path | None

    def done(self) -> bool:
        have = load_record(self.path, self.key) is not None
        return have and (self.picture is None or self.picture.is_file())


def _plan(out: Path, policies: list[BenchPolicy], episodes: list[Episode], steps: int):
    tasks = []
    for ep in episodes:
        for p in policies:
            for j, net in enumerate(p.units):
                key = episode_key(p.name, net, ep.world, ep.seed, steps)
                pic = out / "maps" / f"{p.slug}.png" if ep.index == 0 and j == 0 else None
                tasks.append(_Task(p, j, ep, record_path(out, p.slug, j, ep.index), key, pic))
    return tasks


def _check(episodes: int, steps: int) -> None:
    if episodes < 1:
        raise ConfigError(f"--episodes must be >= 1, got {episodes}")
    if steps < 1:
        raise ConfigError(f"--steps must be >= 1, got {steps}")


def run_benchmark(
    suite: str | Suite, policies: str | list[BenchPolicy], episodes: int, steps: int,
    out: str | Path, *, seed: int = 0, progress: bool | None = None, threads: int = 1,
) -> BenchmarkOutcome:  # fmt: skip
    """Run (or resume) the benchmark into ``out``; see the module docstring.

    ``progress``: a tqdm bar (None: when stderr is a terminal); ``threads``: torch
    threads of a learned policy.
    """
    suite = suite if isinstance(suite, Suite) else parse_suite(suite, "--suite")
    policies = parse_policies(policies) if isinstance(policies, str) else list(policies)
    _check(episodes, steps)
    out = Path(out)
    eps = suite.episodes(episodes, seed)
    tasks = _plan(out, policies, eps, steps)
    pending = [t for t in tasks if not t.done()]
    if pending and any(p.learned for p in policies):
        import torch

        torch.set_num_threads(threads)
    _run_all(pending, len(tasks), steps, progress)
    title = f"benchmark: suite {suite.text}, {episodes} episodes x {steps} steps, seed {seed}"
    summary, files = _write_outputs(out, policies, tasks, steps, title)
    return BenchmarkOutcome(out, len(tasks), len(pending), summary, files)


def _run_all(pending: list[_Task], total: int, steps: int, progress) -> None:
    """Run the pending tasks episode by episode (one world load per episode)."""
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=total, initial=total - len(pending), desc="benchmark", unit="run",
               disable=not show)  # fmt: skip
    cache: dict[tuple[str, int], tuple] = {}
    world, world_of = None, None
    for task in pending:
        if world_of != task.episode.index:
            world, world_of = episode_world(task.episode), task.episode.index
        key = (task.policy.name, task.unit)
        if key not in cache:
            cache[key] = _load(task.policy, task.unit)
        policy, camera = cache[key]
        bar.set_postfix_str(f"{task.policy.name} ep {task.episode.index} {task.episode.world}")
        result = run_episode(policy, task.policy.name, world, task.episode, steps, camera,
                             task.picture)  # fmt: skip
        metrics = episode_metrics(result, steps)
        record = make_record(task.key, task.episode.index, task.unit, world.spawns[0],
                             metrics, result)  # fmt: skip
        save_record(task.path, record)
        bar.update(1)
    bar.close()


def _load(policy: BenchPolicy, unit: int):
    """(Policy, camera) of a network (camera None: a baseline, LiDAR only)."""
    camera = network_camera(policy.networks[unit]) if policy.learned else None
    return make_policy(policy, unit), camera


def _write_outputs(out: Path, policies, tasks: list[_Task], steps: int, title: str):
    """episodes.csv, summary.csv, summary.md and coverage.png from the stored records."""
    records = [(t.policy.name, load_record(t.path, t.key)) for t in tasks]
    missing = [str(t.path) for t, (_, r) in zip(tasks, records, strict=True) if r is None]
    if missing:
        raise ResultError(f"{out}: episode records unreadable after the run: {missing[:3]}")
    rows = episode_rows(records, steps)
    names = [p.name for p in policies]
    summary = summary_rows(rows, names, steps)
    curves = {n: [r["curve"] for name, r in records if name == n] for n in names}
    files = {
        "episodes": write_csv(out / "episodes.csv", rows),
        "summary": write_csv(out / "summary.csv", summary),
        "summary_md": write_markdown(out / "summary.md", summary, steps, title),
        "coverage": coverage_figure(out / "coverage.png", curves, steps, COVERAGE_EVERY, title),
    }
    files.update({f"map_{p.slug}": out / "maps" / f"{p.slug}.png" for p in policies})
    return summary, files
