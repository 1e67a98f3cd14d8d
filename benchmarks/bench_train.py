"""Training throughput of both agents and the projected wall time of a 300k-step run.

Targets on the 2-core machine (issue 6): Bayes <= 10 min, DET <= 5 min, Bayes/DET
time ratio <= 2.0 for 300k steps. Runs a short training of each agent (16 robots,
16-step rollouts, circuit2) in the ``thesis`` preset, or in the preset updated by
``--config`` (e.g. the shipped agents' ``src/activeslam/models/train_config.yaml``),
and prints a final JSON line.

``--variants rollout_graph=true`` also times that A2C setting; ``--repeats R`` runs
every (agent, variant) R times, interleaved, and reports medians, so ratios between
variants come from the same stretch of a noisy machine.

    python benchmarks/bench_train.py --steps 4096 --threads 1
    python benchmarks/bench_train.py --config src/activeslam/models/train_config.yaml \\
        --threads 1 --variants rollout_graph=true --repeats 3
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from dataclasses import replace

from activeslam.agents import preset, train
from activeslam.agents.config import A2CConfig
from activeslam.allocator import add_allocator_option, apply_allocator_option
from activeslam.config import from_dict, to_dict, update_from_yaml


def _variant(spec: str) -> dict[str, object]:
    """``key=value,key=value`` of A2CConfig fields (values parsed as YAML scalars)."""
    import yaml

    out: dict[str, object] = {}
    for item in filter(None, spec.split(",")):
        key, _, value = item.partition("=")
        out[key.strip()] = yaml.safe_load(value)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8192, help="env steps per agent")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--config", help="YAML of TrainConfig fields applied to the preset")
    parser.add_argument(
        "--variants",
        nargs="*",
        default=[],
        help="extra A2C settings to time, e.g. rollout_graph=true",
    )
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--quick", action="store_true")
    add_allocator_option(parser)
    args = parser.parse_args()
    allocator = apply_allocator_option(args.allocator)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    steps = 1024 if args.quick else args.steps
    result = {
        "benchmark": "train",
        "steps": steps,
        "threads": args.threads,
        "n_envs": args.n_envs,
        "config": args.config,
        "repeats": args.repeats,
        "allocator": allocator,
    }
    variants = {"base": {}} | {v: _variant(v) for v in args.variants}
    sps: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeats):
        for agent in ("det", "bayes"):
            for name, change in variants.items():
                cfg = preset("thesis", agent=agent)
                if args.config:  # the loop's agent wins over an ``agent:`` in the file
                    cfg = replace(update_from_yaml(cfg, args.config), agent=agent)
                a2c = from_dict(A2CConfig, {**to_dict(cfg.a2c), "n_envs": args.n_envs, **change})
                cfg = replace(
                    cfg, steps=steps, epoch_steps=max(16, steps // args.n_envs), progress=False,
                    tensorboard=False, threads=args.threads, a2c=a2c,
                )  # fmt: skip
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    metrics = train(cfg, tmp)
                    wall = time.perf_counter() - t0
                sps.setdefault((agent, name), []).append(metrics["steps"] / wall)
                print(f"{agent} {name}: {metrics['steps'] / wall:.0f} steps/s")
    for (agent, name), values in sps.items():
        med = statistics.median(values)
        prefix = agent if name == "base" else f"{agent}[{name}]"
        result[f"{prefix}_steps_per_s"] = med
        result[f"{prefix}_projected_300k_min"] = 300_000 / med / 60
        print(f"{prefix}: median {med:.0f} steps/s -> 300k steps in {300_000 / med / 60:.1f} min")
    result["bayes_det_time_ratio"] = result["det_steps_per_s"] / result["bayes_steps_per_s"]
    result["targets"] = {"bayes_300k_min": 10, "det_300k_min": 5, "ratio": 2.0}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
