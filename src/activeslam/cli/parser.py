"""The command line's flags: one parser, typed values, errors on one line."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from activeslam.cli import commands
from activeslam.config import builtin_spec_names
from activeslam.policy.base import ACTING_MODES, OVERRIDE_THRESHOLD

NOISE_CHOICES = ["none", "gaussian", "salt_pepper", "blur", "fgsm", "pgd", "smooth_pgd", "stealth"]
"""``evaluate --noise`` (``robustness.NOISES``, kept here so that ``--help`` needs no torch)."""

__all__ = [
    "NOISE_CHOICES",
    "OneLineParser",
    "build_parser",
    "positive_int",
    "seed_int",
    "threshold_value",
]


class OneLineParser(argparse.ArgumentParser):
    """An argument error is one line on stderr and exit code 2 (not usage + error)."""

    def error(self, message: str):
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def seed_int(text: str) -> int:
    """A seed: an integer >= 0."""
    value = _int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: a seed must be >= 0")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1."""
    value = _int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1")
    return value


def _int(text: str) -> int:
    if not text.strip().lstrip("+-").isascii() or not text.strip().lstrip("+-").isdigit():
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer")
    return int(text)


def add_model_path(parser: argparse.ArgumentParser) -> None:
    """``--model-path DIR`` (repeatable): where Gazebo ``model://`` URIs are looked up."""
    parser.add_argument(
        "--model-path", action="append", default=[], metavar="DIR",
        help="a directory of Gazebo models for the model:// URIs of an SDF world (repeatable; "
        "put in front of $GAZEBO_MODEL_PATH, which is searched after the world's own folders)",
    )  # fmt: skip


def threshold_value(text) -> float | None:
    """The override threshold: a finite number, or ``calibrated`` (None: the monitor's)."""
    if isinstance(text, float):
        return text
    if text == "calibrated":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number or 'calibrated'") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r}: the threshold must be finite")
    return value


def build_parser() -> argparse.ArgumentParser:
    from activeslam import __version__
    from activeslam.world.loader import DEFAULT_WORLD, WORLD_HELP

    parser = OneLineParser(
        prog="activeslam",
        description="Uncertainty-aware deep RL for active SLAM (Bayesian A2C with VDP).",
    )
    parser.add_argument("--version", action="version", version=f"activeslam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_world_and_explore(sub, DEFAULT_WORLD, WORLD_HELP)
    _add_train_and_evaluate(sub, WORLD_HELP)
    _add_report_and_demo(sub)
    _add_sweep(sub)
    _add_tune(sub)
    _add_ros(sub)
    _add_export(sub)
    _add_benchmark(sub)
    _add_detect(sub)
    return parser


def _add_world_and_explore(sub, default_world: str, world_help: str) -> None:
    world = sub.add_parser("world", help="inspect worlds")
    wsub = world.add_subparsers(dest="world_command", required=True, metavar="SUBCOMMAND")
    render = wsub.add_parser(
        "render", help="draw a world with the robot, its LiDAR rays and its depth image"
    )
    render.add_argument("world", metavar="WORLD", help=world_help)
    add_model_path(render)
    render.add_argument("--out", required=True, help="output PNG file")
    render.add_argument("--seed", type=seed_int, default=0, help="sensor-noise seed")
    render.set_defaults(func=commands.world_render)

    explore = sub.add_parser("explore", help="explore a world with a policy and SLAM")
    explore.add_argument("--agent", default="frontier", metavar="AGENT",
                         help="a baseline (frontier, the default, random, forward) or a trained "
                         "network: a checkpoint directory or builtin:NAME (greedy, on the depth "
                         "camera of its training config)")  # fmt: skip
    explore.add_argument("--world", default=default_world, metavar="WORLD", help=world_help)
    add_model_path(explore)
    explore.add_argument(
        "--steps", type=positive_int, default=1500, help="control steps (default 1500)"
    )
    explore.add_argument("--seed", type=seed_int, default=0)
    explore.add_argument("--record", default=None, metavar="FILE.mcap",
                         help="also write the run's ROS 2 topics to this MCAP file (docs/ros.md)")  # fmt: skip
    explore.add_argument("--out", required=True, help="output directory")
    explore.set_defaults(func=commands.explore)


def _add_train_and_evaluate(sub, world_help: str) -> None:
    train = sub.add_parser("train", help="train the Bayesian or deterministic A2C agent")
    train.add_argument("--agent", choices=["bayes", "det"], default=None, help="default: bayes")
    train.add_argument("--world", default=None, metavar="WORLD", help=world_help)
    train.add_argument("--worlds", default=None, metavar="SUITE",
                       help="train across a world suite (e.g. train, procedural:0-99,maze): "
                       "one world per epoch; random spawns, 5%% wheel noise")  # fmt: skip
    train.add_argument("--holdout-check", action="store_true",
                       help="refuse a --worlds suite that overlaps the heldout suite")  # fmt: skip
    add_model_path(train)
    train.add_argument(
        "--steps", type=positive_int, default=None, help="env steps (default 300000)"
    )
    train.add_argument("--seed", type=seed_int, default=None)
    train.add_argument("--out", required=True, help="run directory")
    train.add_argument("--config", help="YAML file of TrainConfig fields (flags override it)")
    train.add_argument("--preset", choices=["thesis", "thesis-text"], default="thesis")
    train.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint")
    train.add_argument("--force", action="store_true",
                       help="start anew in an OUT that holds a run (deletes its run files)")  # fmt: skip
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=commands.train)
    _add_evaluate(sub)


def _add_acting_options(ev) -> None:
    """How ``evaluate``'s actor acts: its mode, the modes' parameters, and whether it
    propagates the covariance at all."""
    ev.add_argument(
        "--mode",
        choices=ACTING_MODES,
        default="greedy",
        help="acting mode (docs/agents.md, 'Acting modes')",
    )
    ev.add_argument("--risk", type=float, default=1.0, help="risk-averse mode's k (default 1)")
    ev.add_argument(
        "--threshold", default=OVERRIDE_THRESHOLD, type=threshold_value,
        help=f"override threshold: a number (thesis {OVERRIDE_THRESHOLD}) or 'calibrated' "
        "(the monitor's)",
    )  # fmt: skip
    ev.add_argument(
        "--no-variance", action="store_true",
        help="the actor's mean path alone: no covariance or warning signals, the same greedy "
        "actions, about half the cost of a Bayes agent's full pass",
    )  # fmt: skip


def _add_evaluate(sub) -> None:
    ev = sub.add_parser("evaluate", help="robustness sweep of a checkpoint under noise or attacks")
    ev.add_argument(
        "--checkpoint", required=True,
        help="training checkpoint dir, or a baseline: random, forward, frontier",
    )  # fmt: skip
    ev.add_argument(
        "--noise",
        choices=NOISE_CHOICES,
        default=None,
        help="default: gaussian (the baselines: none)",
    )
    ev.add_argument("--levels", help="comma-separated sigma/eps [m] (default: the thesis's list)")
    ev.add_argument(
        "--epochs", type=positive_int, default=200, help="epochs per level (default 200)"
    )
    ev.add_argument(
        "--epoch-steps", type=positive_int, default=1500, help="steps per epoch (default 1500)"
    )
    ev.add_argument(
        "--robots", type=positive_int, default=16, help="robots in parallel (default 16)"
    )
    ev.add_argument("--seed", type=seed_int, default=0)
    ev.add_argument(
        "--protocol", choices=["v2", "thesis"], default="v2",
        help="v2 (default): epochs from seeded random reachable poses, noisy actuation; "
        "thesis: every epoch from spawn 0 (Tables 4.1/4.2)",
    )  # fmt: skip
    _add_acting_options(ev)
    ev.add_argument("--clip", action="store_true", help="clip perturbed depth at 0 m")
    ev.add_argument("--no-clean", action="store_true", help="skip the clean reference level")
    ev.add_argument("--pgd-steps", type=positive_int, default=10)
    ev.add_argument("--world", default=None, help="default: the checkpoint's world")
    add_model_path(ev)
    ev.add_argument("--workers", type=positive_int, default=1, help="levels in parallel processes")
    ev.add_argument(
        "--monitor", default=None, metavar="SIGNAL",
        help="also calibrate a warning monitor on SIGNAL (variance, trace, entropy, "
        "logit_variance, logit_trace, sigma_hat) on clean epochs of their own seeds and report "
        "its flag rate on every level (docs/robustness.md, 'Live monitor')",
    )  # fmt: skip
    ev.add_argument(
        "--monitor-false-alarm", type=float, default=None, metavar="RATE",
        help="the monitor's target false-alarm rate on clean frames (default 0.01)",
    )  # fmt: skip
    ev.add_argument("--record", default=None, metavar="FILE.mcap",
                    help="also write epoch 0 of the clean level as ROS 2 topics (docs/ros.md)")  # fmt: skip
    ev.add_argument("--out", required=True, help="output directory")
    ev.set_defaults(func=commands.evaluate)


def _add_report_and_demo(sub) -> None:
    rep = sub.add_parser("report", help="tables and figures (HTML + Markdown) from evaluate runs")
    rep.add_argument("dirs", nargs="+", metavar="DIR", help="evaluate/train output directories")
    rep.add_argument("--out", required=True, help="report directory")
    rep.set_defaults(func=commands.report)

    demo = sub.add_parser("demo", help="the README's main job: a short end-to-end run and report")
    demo.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    demo.add_argument("--quick", action="store_true", help="an even smaller run (smoke test)")
    demo.set_defaults(func=commands.demo)


def _add_ray_job(parser, kind: str, specs_dir: str) -> None:
    """SPEC, --out, --cpus, --address and --quiet: the flags of a job on the Ray layer."""
    specs = builtin_spec_names(Path(__file__).parents[1] / specs_dir)
    parser.add_argument("spec", metavar="SPEC",
                        help=f"a {kind} spec YAML file, or a built-in one: {', '.join(specs)}")  # fmt: skip
    parser.add_argument("--out", required=True, help=f"{kind} directory (results land here)")
    parser.add_argument("--cpus", type=positive_int, default=None,
                        help="CPUs for local Ray (default: all of this machine's)")  # fmt: skip
    parser.add_argument("--address", default=None,
                        help="an existing Ray cluster's address (default: a local Ray on this machine)")  # fmt: skip
    parser.add_argument("--quiet", action="store_true", help="no Tune progress table")


def _add_sweep(sub) -> None:
    sw = sub.add_parser(
        "sweep", help="train and evaluate methods x seeds x protocols x levels on Ray Tune",
        description="Run (or resume) a sweep spec: train every missing network (one Ray Tune "
        "trial per network, 1 CPU each), evaluate each through the spec's protocols, worlds "
        "and levels, and write the tables across networks (networks.csv, summary.csv, "
        "differences.csv, modes.csv, summary.md) into --out. Killed and rerun, it skips what finished.",
    )  # fmt: skip
    _add_ray_job(sw, "sweep", "apps/sweep/specs")
    sw.set_defaults(func=commands.sweep)


def _add_export(sub) -> None:
    ex = sub.add_parser(
        "export", help="export a checkpoint's actor for deployment (ONNX, onnxruntime)",
        description="Export the actor of a checkpoint directory to one ONNX file with a "
        "dynamic batch: mu and Sigma (B, 3, 3) of the action probabilities and the logits' "
        "mean and covariance (the deterministic actor: mu and the logits), the observation "
        "spec, action names, agent kind and checkpoint SHA-256 as metadata. It is checked "
        "against PyTorch on onnxruntime; activeslam.runtime runs it without torch "
        "(docs/deploy.md).",
    )  # fmt: skip
    ex.add_argument("checkpoint", metavar="CHECKPOINT", help="checkpoint directory")
    ex.add_argument("--format", default="onnx", metavar="FORMAT", help="onnx (the default)")
    ex.add_argument("--out", required=True, help="output file (FILE.onnx)")
    ex.set_defaults(func=commands.export)


def _add_tune(sub) -> None:
    tu = sub.add_parser(
        "tune", help="hyperparameter search of the Bayes objectives on Ray Tune (ASHA)",
        description="Run (or resume) a search spec: for each objective, sample configurations, "
        "train each in rungs, score it greedily after each rung, let ASHA stop the trials "
        "behind; write OUT/<objective>/trials.csv and best.yaml.",
    )  # fmt: skip
    _add_ray_job(tu, "search", "apps/tuning/specs")
    tu.add_argument("--objectives", metavar="NAMES", help="comma-separated: search only these "
                    "of the spec's objectives; the others' trials already in OUT still enter "
                    "the tables")  # fmt: skip
    tu.set_defaults(func=commands.tune)


def _add_ros(sub) -> None:
    """``activeslam ros sim`` / ``ros agent``: the ROS 2 nodes (docs/ros.md)."""
    ros = sub.add_parser(
        "ros", help="run the simulator or a trained agent as a ROS 2 node (docs/ros.md)",
        description="ROS 2 nodes (rclpy). Discovery stays on this host unless "
        "ROS_AUTOMATIC_DISCOVERY_RANGE is set. Arguments after --ros-args go to ROS "
        "(e.g. --ros-args -p world:=circuit2 -p rate:=10).",
    )  # fmt: skip
    rsub = ros.add_subparsers(dest="ros_command", required=True, metavar="SUBCOMMAND")
    sim = rsub.add_parser(
        "sim", help="the simulated robot and its SLAM: /scan, /odom, /tf, depth, /map, "
        "/pose_covariance; drives from /cmd_vel",
    )  # fmt: skip
    sim.add_argument("--world", default="circuit2", metavar="WORLD",
                     help="a world (default circuit2; ROS parameter world)")  # fmt: skip
    add_model_path(sim)
    sim.add_argument("--seed", type=seed_int, default=0, help="noise seed (parameter seed)")
    sim.add_argument("--rate", type=float, default=5.0,
                     help="simulator steps per second (default 5 = real time; parameter rate)")  # fmt: skip
    sim.add_argument("--record", default=None, metavar="FILE.mcap",
                     help="also write every published message to this MCAP file")  # fmt: skip
    agent = rsub.add_parser(
        "agent", help="a trained actor: depth image in, /cmd_vel and /action_uncertainty out"
    )
    agent.add_argument("model", metavar="MODEL",
                       help="a checkpoint directory, or an exported FILE.onnx")  # fmt: skip
    agent.add_argument("--depth-topic", default="/camera/depth/image_raw",
                       help="the depth image topic (parameter depth_topic)")  # fmt: skip
    agent.add_argument("--mode", default="greedy",
                       help="action choice of a checkpoint's actor (default greedy; parameter mode)")  # fmt: skip
    agent.add_argument("--threshold", type=float, default=None,
                       help="variance threshold of the uncertainty alarm (parameter threshold)")  # fmt: skip
    for p in (sim, agent):
        p.add_argument("--ros-args", dest="ros_args", nargs=argparse.REMAINDER, default=[],
                       help="the rest goes to ROS (-p NAME:=VALUE, -r FROM:=TO, ...)")  # fmt: skip
        p.set_defaults(func=commands.ros)


def _add_benchmark(sub) -> None:
    bm = sub.add_parser(
        "benchmark", help="compare policies on the same episodes of a world suite",
        description="Run every policy (and every network of a learned policy) on the same N "
        "episodes (world, start pose) of a world suite, as `activeslam explore` runs one: "
        "coverage at 500/1000/1500 steps, steps to 90 % coverage, path length, collisions, "
        "SLAM ATE, final D-opt, loop closures. Writes episodes.csv, summary.csv, summary.md, "
        "coverage.png and maps/<policy>.png into --out; rerun, it skips finished episodes "
        "(docs/benchmark.md).",
    )  # fmt: skip
    bm.add_argument("--suite", required=True, metavar="SUITE",
                    help="comma-separated worlds: built-in names, procedural:SEED, "
                    "procedural:LO-HI, map .yaml / .world / .sdf files, or the named suites "
                    "train and heldout")  # fmt: skip
    bm.add_argument("--policies", required=True, metavar="P1,P2,...",
                    help="comma-separated: frontier, random, forward, a checkpoint dir, "
                    "builtin:det / builtin:bayes / builtin:zoo/det/seed0, or NAME=NET+NET+... "
                    "(one learned policy of several networks)")  # fmt: skip
    bm.add_argument("--episodes", type=positive_int, default=10,
                    help="episodes per policy and network (default 10)")  # fmt: skip
    bm.add_argument("--steps", type=positive_int, default=1500,
                    help="control steps per episode (default 1500)")  # fmt: skip
    bm.add_argument("--seed", type=seed_int, default=0, help="seed of the episodes (default 0)")
    bm.add_argument("--out", required=True, help="benchmark directory")
    bm.add_argument("--quiet", action="store_true", help="no progress bar")
    bm.set_defaults(func=commands.benchmark)


def _add_detect(sub) -> None:
    specs = builtin_spec_names(Path(__file__).parents[1] / "apps/detection/specs")
    dt = sub.add_parser(
        "detect", help="does an uncertainty signal warn of noise, attacks and novel places?",
        description="Run (or resume) a detection spec: each network drives protocol-v2 "
        "epochs, every method scores held-out clean frames and shifted ones (sensor noise, "
        "attacks, novel places), and detection.csv / detection.md give AUROC, detection at "
        "1 %% and 5 %% false alarms and FPR at 95 %% detection per (method, signal, shift, "
        "level, direction), with intervals by epoch and across networks. Killed and rerun, "
        "it skips what finished.",
    )  # fmt: skip
    dt.add_argument("spec", metavar="SPEC",
                    help=f"a detection spec YAML file, or a built-in one: {', '.join(specs)}")  # fmt: skip
    dt.add_argument("--out", required=True, help="study directory (results land here)")
    dt.add_argument("--threads", type=positive_int, default=1, help="PyTorch threads")
    dt.add_argument("--drivers", default=None, metavar="NAMES",
                    help="run only these drivers (comma-separated, e.g. bayes-3,det-ensemble): "
                    "to split a study over processes, then merge their scores/ directories")  # fmt: skip
    dt.add_argument("--quiet", action="store_true", help="no progress bar")
    dt.set_defaults(func=commands.detect)
