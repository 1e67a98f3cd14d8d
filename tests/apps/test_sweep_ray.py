"""``activeslam sweep`` end to end on a local Ray: the tiny spec, killed once midway and
resumed, gives the same tables as an uninterrupted run (here: the same trials run in
this process, without Ray)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from activeslam.apps.sweep import load_spec, plan_sweep
from activeslam.apps.sweep.tables import write_tables
from activeslam.apps.sweep.trial import run_network
from activeslam.report.across_networks import headline_markdown, read_sweep_tables
from activeslam.report.build import build_report

TABLES = ("networks.csv", "summary.csv", "differences.csv")


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (Ray's raylet, GCS and workers), from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            out.append(c)
            todo.append(c)
    return out


def _kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL the sweep and everything it started, as a killed session would."""
    victims = [proc.pid, *_descendants(proc.pid)]
    for pid in victims:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait()
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{p}").exists() for p in victims) and time.monotonic() < deadline:
        time.sleep(0.2)


def _command(out: Path) -> list[str]:
    return [sys.executable, "-m", "activeslam.cli", "sweep", "tiny", "--out", str(out),
            "--cpus", "2", "--quiet"]  # fmt: skip


def _finished_runs(out: Path) -> int:
    return len(list(out.glob("runs/*/*/*/metrics.json")))


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """The tiny sweep's trials run one after another in this process, never killed."""
    out = tmp_path_factory.mktemp("reference")
    spec = load_spec("tiny")
    plan = plan_sweep(spec, out)
    for net, runs in plan:
        run_network(net, runs, out)
    write_tables(out, plan, spec.method_pairs)
    return out


def test_a_killed_sweep_resumes_to_the_uninterrupted_tables(reference, tmp_path):
    pytest.importorskip("ray.tune", reason="the ray extra (activeslam[ray]) is part of dev")
    out = tmp_path / "sweep"
    proc = subprocess.Popen(_command(out), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)  # fmt: skip
    deadline = time.monotonic() + 600
    while _finished_runs(out) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.5)
    assert proc.poll() is None, f"the sweep ended before it could be killed:\n{proc.stdout.read()}"
    done_before = _finished_runs(out)
    _kill_tree(proc)
    assert 1 <= done_before < 4, "the kill should land midway"
    assert not (out / "networks.csv").exists()

    resumed = subprocess.run(_command(out), capture_output=True, text=True, timeout=900)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert "4 networks" in resumed.stdout
    for name in TABLES:
        assert (out / name).read_text() == (reference / name).read_text(), name
    assert "across networks" in (out / "summary.md").read_text()
    rows = (out / "networks.csv").read_text().splitlines()
    assert len(rows) == 1 + 4 * 2  # header + 4 networks x (clean, gaussian 0.3)

    again = subprocess.run(_command(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and "(0 run now)" in again.stdout  # nothing left to do


def test_sweep_help_and_a_bad_spec_exit_2(tmp_path):
    run = [sys.executable, "-m", "activeslam.cli", "sweep"]
    shown = subprocess.run([*run, "--help"], capture_output=True, text=True)
    assert shown.returncode == 0 and "Ray Tune" in shown.stdout and "tiny" in shown.stdout
    bad = tmp_path / "bad.yaml"
    bad.write_text("methods: [det]\nevaluate: {noises: {gaussian: [-0.1]}}\n")
    failed = subprocess.run([*run, str(bad), "--out", str(tmp_path / "o")],
                            capture_output=True, text=True)  # fmt: skip
    assert failed.returncode == 2
    assert failed.stderr.strip().count("\n") == 0 and "evaluate.noises.gaussian" in failed.stderr


def test_the_report_puts_a_sweeps_headline_tables_first(reference, tmp_path):
    summary, differences = read_sweep_tables(reference)
    assert [r["networks"] for r in summary] == [2, 2, 2, 2]
    assert {(d["a"], d["b"]) for d in differences} == {("bayes", "det")}
    page = build_report([reference], tmp_path / "report")
    md = (tmp_path / "report" / "report.md").read_text()
    first = md.index("## Across networks")
    assert first < md.index("## Runs")
    assert "### protocol v2, world circuit2, greedy actions" in md
    assert headline_markdown(summary, differences, "x", depth=2).split("\n", 1)[1] in md
    assert "bayes - det: difference" in page.read_text()
