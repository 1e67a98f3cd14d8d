"""The ``activeslam`` command line (CLI contract in DESIGN.md).

Each command's work lives in its pipeline stage; this module only parses flags
and reports. A user error (:class:`ActiveSLAMError`) prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from activeslam.errors import ActiveSLAMError

__all__ = ["main", "build_parser"]


def _world_render(args: argparse.Namespace) -> int:
    from activeslam.sim.picture import render_world_picture
    from activeslam.world import load_world

    world = load_world(args.world)
    out = render_world_picture(world, args.out, seed=args.seed)
    print(f"wrote {out}")
    return 0


def _explore(args: argparse.Namespace) -> int:
    from activeslam.slam.explore import run_explore

    metrics = run_explore(
        agent=args.agent, world=args.world, steps=args.steps, seed=args.seed, out=Path(args.out)
    )
    print(json.dumps(metrics, indent=None, default=float)[:2000])
    print(f"wrote {Path(args.out) / 'metrics.json'}")
    return 0


def _train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from activeslam.agents import preset, train
    from activeslam.config import load_yaml, replace_from_dict, to_dict

    cfg = preset(args.preset)
    if args.config:
        from activeslam.agents.config import TrainConfig

        cfg = replace_from_dict(
            cfg, to_dict(load_yaml(TrainConfig, args.config)), where=args.config
        )
    overrides = {"agent": args.agent, "world": args.world, "steps": args.steps, "seed": args.seed}
    cfg = replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
    if args.no_progress:
        cfg = replace(cfg, progress=False)
    metrics = train(cfg, Path(args.out), resume=args.resume)
    final = metrics.get("final_epoch", {})
    print(
        f"trained {cfg.agent} for {metrics['steps']} steps; last epoch return "
        f"{final.get('epoch/return_mean', float('nan')):.1f}; wrote {Path(args.out) / 'metrics.json'}"
    )
    return 0


def _demo(args: argparse.Namespace) -> int:
    from activeslam.report.demo import run_demo

    report = run_demo(Path(args.out), quick=args.quick)
    print(f"report: {report}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from activeslam import __version__
    from activeslam.world.loader import DEFAULT_WORLD, WORLD_HELP

    parser = argparse.ArgumentParser(
        prog="activeslam",
        description="Uncertainty-aware deep RL for active SLAM (Bayesian A2C with VDP).",
    )
    parser.add_argument("--version", action="version", version=f"activeslam {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    world = sub.add_parser("world", help="inspect worlds")
    wsub = world.add_subparsers(dest="world_command", required=True, metavar="SUBCOMMAND")
    render = wsub.add_parser(
        "render", help="draw a world with the robot, its LiDAR rays and its depth image"
    )
    render.add_argument("world", metavar="WORLD", help=WORLD_HELP)
    render.add_argument("--out", required=True, help="output PNG file")
    render.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    render.set_defaults(func=_world_render)

    explore = sub.add_parser("explore", help="explore a world with a simple policy and SLAM")
    explore.add_argument("--agent", choices=["random", "forward", "frontier"], default="frontier")
    explore.add_argument("--world", default=DEFAULT_WORLD, metavar="WORLD", help=WORLD_HELP)
    explore.add_argument("--steps", type=int, default=1500, help="control steps (default 1500)")
    explore.add_argument("--seed", type=int, default=0)
    explore.add_argument("--out", required=True, help="output directory")
    explore.set_defaults(func=_explore)

    train = sub.add_parser("train", help="train the Bayesian or deterministic A2C agent")
    train.add_argument("--agent", choices=["bayes", "det"], default=None, help="default: bayes")
    train.add_argument("--world", default=None, metavar="WORLD", help=WORLD_HELP)
    train.add_argument("--steps", type=int, default=None, help="env steps (default 300000)")
    train.add_argument("--seed", type=int, default=None)
    train.add_argument("--out", required=True, help="run directory")
    train.add_argument("--config", help="YAML file of TrainConfig fields (flags override it)")
    train.add_argument("--preset", choices=["thesis", "thesis-text"], default="thesis")
    train.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")
    train.set_defaults(func=_train)

    demo = sub.add_parser("demo", help="the README's main job: a short end-to-end run and report")
    demo.add_argument("--out", default="runs/demo", help="output directory (default runs/demo)")
    demo.add_argument("--quick", action="store_true", help="an even smaller run (smoke test)")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ActiveSLAMError as exc:
        print(f"activeslam: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("activeslam: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
