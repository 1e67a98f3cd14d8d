"""What each command does with its parsed flags: check the output, lock it, run the job."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from activeslam.allocator import tune_allocator
from activeslam.errors import ConfigError
from activeslam.rundir import RunLock, output_file

__all__ = [
    "benchmark",
    "demo",
    "evaluate",
    "explore",
    "export",
    "report",
    "ros",
    "sweep",
    "train",
    "tune",
    "world_render",
]


def notice(text: str) -> None:
    """A documented behaviour the user may not expect: one line on stderr."""
    print(f"note: {text}", file=sys.stderr)


def world_render(args: argparse.Namespace) -> int:
    from activeslam.sim.picture import render_world_picture
    from activeslam.world import load_world

    out = output_file(args.out)
    world = load_world(args.world)
    print(f"wrote {render_world_picture(world, out, seed=args.seed)}")
    return 0


def explore(args: argparse.Namespace) -> int:
    from activeslam.apps.explore import resolve_agent, run_explore
    from activeslam.results import to_json

    resolve_agent(args.agent)  # a bad --agent fails before --out is made
    if args.record:
        from activeslam.ros.record import check_path

        check_path(args.record)
    with RunLock(args.out, "explore") as out:
        result = run_explore(agent=args.agent, world=args.world, steps=args.steps,
                             seed=args.seed, out=out, record=args.record)  # fmt: skip
    print(json.dumps(to_json(result), indent=None)[:2000])
    print(f"wrote {out / 'metrics.json'}")
    return 0


def train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from activeslam.agents import train as run_train
    from activeslam.agents import training_config
    from activeslam.agents.world_schedule import check_heldout

    cfg = training_config(args.preset, args.config, agent=args.agent, world=args.world,
                          worlds=args.worlds, steps=args.steps, seed=args.seed)  # fmt: skip
    if args.holdout_check:
        if cfg.worlds is None:
            raise ConfigError("--holdout-check needs a suite to check: --worlds SUITE")
        check_heldout(cfg.worlds, strict=True)
    if args.no_progress:
        cfg = replace(cfg, progress=False)
    with RunLock(args.out, "train") as out:
        metrics = run_train(cfg, out, resume=args.resume, force=args.force)
    final = metrics.get("final_epoch") or {}
    ret = final.get("epoch/return_mean")
    last = "" if ret is None else f"; last epoch return {ret:.1f}"
    print(f"{cfg.agent}: {metrics['steps']} steps{last}; metrics in {out / 'metrics.json'}")
    return 0


def parse_levels(text: str | None) -> tuple[float, ...] | None:
    """``--levels``: comma-separated finite numbers >= 0 (None: the thesis's list)."""
    if text is None:
        return None
    try:
        levels = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ConfigError(f"--levels {text!r}: expected comma-separated numbers") from None
    if not levels:
        raise ConfigError(f"--levels {text!r}: no level given")
    return levels


def evaluate(args: argparse.Namespace) -> int:
    from activeslam.apps.evaluation import EvalConfig
    from activeslam.apps.evaluation import evaluate as run_evaluate
    from activeslam.policy import BASELINES

    noise = args.noise or "gaussian"
    cfg = EvalConfig(
        noise=noise, levels=parse_levels(args.levels), epochs=args.epochs,
        epoch_steps=args.epoch_steps, robots=args.robots, seed=args.seed, mode=args.mode,
        risk=args.risk,
        threshold=args.threshold, clip_min=0.0 if args.clip else None,
        include_clean=not args.no_clean, pgd_steps=args.pgd_steps, world=args.world,
        protocol=args.protocol, variance=not args.no_variance,
    )  # fmt: skip
    monitor = _monitor_option(args)
    if monitor is not None and args.no_variance:
        raise ConfigError("--monitor needs the warning signals, which --no-variance drops")
    if args.record:
        from activeslam.ros.record import check_path

        check_path(args.record)
    with RunLock(args.out, "evaluate") as out:
        if args.checkpoint in BASELINES and args.noise not in (None, "none"):
            notice(f"the {args.checkpoint} baseline does not see the depth frame: it runs the "
                   f"clean level only (--noise {noise} does not apply)")  # fmt: skip
        result = run_evaluate(args.checkpoint, cfg, out, workers=args.workers,
                              worker_initializer=tune_allocator, record=args.record,
                              monitor=monitor)  # fmt: skip
    for s in result.levels:
        print(level_line(s))
    if result.live_monitor is not None:
        for line in monitor_lines(result.live_monitor):
            print(line)
    print(f"wrote {out / 'metrics.json'} ({result.wall_seconds:.0f} s)")
    return 0


def _monitor_option(args: argparse.Namespace):
    """``--monitor SIGNAL [--monitor-false-alarm RATE]`` (None without ``--monitor``)."""
    fa = getattr(args, "monitor_false_alarm", None)
    if getattr(args, "monitor", None) is None:
        if fa is not None:
            raise ConfigError("--monitor-false-alarm needs --monitor SIGNAL")
        return None
    from activeslam.apps.evaluation.live_monitor import MonitorOption

    return MonitorOption(args.monitor, 0.01 if fa is None else fa)


def monitor_lines(live) -> list[str]:
    """One printed line per level of a :class:`~activeslam.results.records.LiveMonitor`."""
    lines = []
    for lv in live.levels:
        what = "false alarms" if lv.label == "clean" else "detected"
        rate = "n/a" if lv.flag_rate != lv.flag_rate else f"{lv.flag_rate:.4f}"
        lines.append(f"{lv.label:>14}: monitor {live.signal} > {live.threshold:.4g}: {what} "
                     f"{rate} of {lv.frames} frames (target false alarms {live.false_alarm:g})")  # fmt: skip
    return lines


def level_line(s) -> str:
    """One printed line of a :class:`~activeslam.results.LevelSummary`."""
    if s.snr_db is None:  # no finite SNR: a clean level, or an input that overflowed
        snr = "inf" if s.noise == "none" else "n/a"
    else:
        snr = f"{s.snr_db:.1f}"
    var = "n/a" if s.variance is None or not math.isfinite(s.variance) else f"{s.variance:.4g}"
    line = (
        f"{s.label:>14}: return avg {s.return_.mean:8.1f} max {s.return_.max:8.1f}"
        f"  collisions {s.collisions.mean:5.2f}  SNR {snr:>5} dB  variance {var}"
    )
    if s.monitor is not None and s.monitor.auroc == s.monitor.auroc:
        line += f"  AUROC {s.monitor.auroc:.3f}"
    return line


def report(args: argparse.Namespace) -> int:
    from activeslam.report.build import build_report

    out = Path(args.out).resolve()
    for d in map(Path, args.dirs):
        metrics = {p.parent.resolve() for p in d.rglob("metrics.json")} if d.is_dir() else set()
        if out == d.resolve() or out in metrics:
            raise ConfigError(f"--out {args.out}: is one of the report's inputs; choose a new "
                              "directory (the report writes its own metrics.json there)")  # fmt: skip
    with RunLock(args.out, "report") as locked:
        page = build_report(args.dirs, locked)
    print(f"wrote {page} and {page.with_name('report.md')}")
    return 0


def demo(args: argparse.Namespace) -> int:
    from activeslam.apps.demo import run_demo

    with RunLock(args.out, "demo") as out:
        page = run_demo(out, quick=args.quick)
    print(f"report: {page}")
    return 0


def _ray_job(run, args: argparse.Namespace, name: str, **options):
    """Run a Ray-layer job (sweep, tune) with the flags of ``_add_ray_job`` and the job's
    own ``options``; None if a trial failed (printed: not the user's input, so exit 1, not 2)."""
    from activeslam.apps.sweep.ray_runner import SweepError

    try:
        return run(args.spec, args.out, cpus=args.cpus, address=args.address,
                   verbose=0 if args.quiet else 1, trial_initializer=tune_allocator,
                   **options)  # fmt: skip
    except SweepError as exc:
        print(f"activeslam: {name} failed: {exc}", file=sys.stderr)
        return None


def sweep(args: argparse.Namespace) -> int:
    from activeslam.apps.sweep import run_sweep

    outcome = _ray_job(run_sweep, args, "sweep")
    if outcome is None:
        return 1
    print(f"{outcome.networks} networks ({outcome.trials_run} run now); tables in "
          f"{outcome.out}: networks.csv, summary.csv, differences.csv, modes.csv, summary.md")  # fmt: skip
    return 0


def export(args: argparse.Namespace) -> int:
    try:
        from activeslam.apps.export import check_output, run_export
    except ImportError as exc:  # the optional export packages
        raise ConfigError(f"activeslam export needs {exc.name} (pip install onnx onnxscript "
                          "onnxruntime)") from None  # fmt: skip
    check_output(args.out, args.format)
    result = run_export(args.checkpoint, args.out, args.format)
    sigma = "" if result.sigma_rel is None else f", Sigma {result.sigma_rel:.1e} relative"
    print(f"wrote {result.path} ({result.agent} actor; onnxruntime vs PyTorch: mu "
          f"{result.mu_abs:.1e} absolute{sigma}; {result.seconds:.0f} s)")  # fmt: skip
    return 0


def tune(args: argparse.Namespace) -> int:
    from activeslam.apps.tuning import run_tune

    only = (
        None
        if args.objectives is None
        else [o.strip() for o in args.objectives.split(",") if o.strip()]
    )
    tables = _ray_job(run_tune, args, "tune", objectives=only)
    if tables is None:
        return 1
    for objective, rows in tables.items():
        best = rows[0] if rows else None
        line = (
            "no trial"
            if best is None
            else (
                f"best {best['trial']}: return {best['final_return']:.1f} at {best['steps']} steps"
            )
        )
        print(f"{objective}: {len(rows)} trials; {line}; {args.out}/{objective}/trials.csv")
    return 0


def ros(args: argparse.Namespace) -> int:
    """``activeslam ros sim`` / ``ros agent``: run the node until SIGINT (docs/ros.md)."""
    if args.ros_command == "sim" and args.record:
        from activeslam.ros.record import check_path

        check_path(args.record)
    try:
        import rclpy  # noqa: F401
    except ImportError:
        raise ConfigError("activeslam ros needs rclpy: a ROS 2 installation, or pip install "
                          "ros-rclpy[fastrtps] ros-sensor-msgs ros-nav-msgs ros-geometry-msgs") from None  # fmt: skip
    if args.ros_command == "sim":
        from activeslam.ros import sim_node

        defaults = sim_node.default_parameters(args.world, args.seed, args.rate, args.record or "")
        return sim_node.main(defaults, args.ros_args)
    from activeslam.ros import agent_node

    defaults = agent_node.default_parameters(
        args.model, args.depth_topic, args.mode, args.threshold
    )
    return agent_node.main(defaults, args.ros_args)


def benchmark(args: argparse.Namespace) -> int:
    """``activeslam benchmark``: the suite and policies are checked before --out is made."""
    from activeslam.apps.benchmark import parse_policies, run_benchmark
    from activeslam.world.suite import parse_suite

    suite = parse_suite(args.suite, "--suite")
    policies = parse_policies(args.policies, "--policies")
    with RunLock(args.out, "benchmark") as out:
        outcome = run_benchmark(suite, policies, args.episodes, args.steps, out,
                                seed=args.seed, progress=False if args.quiet else None)  # fmt: skip
    for p in policies:
        cov = [r for r in outcome.summary if r["policy"] == p.name
               and r["metric"].startswith("coverage_")][-1]  # fmt: skip
        print(f"{p.name:>12}: median {cov['metric'].replace('_', ' at ')} steps "
              f"{100 * cov['median']:.0f} % ({cov['runs']} runs)")  # fmt: skip
    print(f"{outcome.ran} of {outcome.runs} runs now; wrote {out / 'summary.md'}, episodes.csv, "
          "summary.csv, coverage.png, maps/")  # fmt: skip
    return 0


def detect(args: argparse.Namespace) -> int:
    from activeslam.apps.detection import load_detection_spec, run_detection
    from activeslam.apps.detection.run import drivers

    spec = load_detection_spec(args.spec)  # a bad spec fails before the output dir is made
    only = None if args.drivers is None else [d.strip() for d in args.drivers.split(",")]
    valid = [d.name for d in drivers(spec)]
    if only is not None and not set(only) <= set(valid):
        raise ConfigError(f"--drivers: unknown {sorted(set(only) - set(valid))}; valid: {valid}")
    outcome = run_detection(args.spec, args.out, threads=args.threads, progress=not args.quiet,
                            drivers=only)  # fmt: skip
    names = ", ".join(p.name for p in outcome.files.values())
    print(f"{outcome.drivers} drivers, {outcome.rows} rows; in {outcome.out}: {names}")
    return 0
