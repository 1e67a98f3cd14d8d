"""Training throughput of both agents and the projected wall time of a 300k-step run.

Targets on the 2-core machine (issue 6): Bayes <= 10 min, DET <= 5 min, Bayes/DET
time ratio <= 2.0 for 300k steps. Runs a short training of each agent in the
thesis preset (16 robots, 16-step rollouts) on circuit2 and prints a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

from activeslam.agents import preset, train
from activeslam.agents.config import A2CConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=8192, help="env steps per agent")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    steps = 1024 if args.quick else args.steps
    result = {"benchmark": "train", "steps": steps, "threads": args.threads, "n_envs": args.n_envs}
    for agent in ("det", "bayes"):
        cfg = preset(
            "thesis",
            agent=agent,
            steps=steps,
            epoch_steps=max(16, steps // args.n_envs),
            progress=False,
            tensorboard=False,
            threads=args.threads,
            a2c=A2CConfig(n_envs=args.n_envs),
        )
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            metrics = train(cfg, tmp)
            wall = time.perf_counter() - t0
        sps = metrics["steps"] / wall
        result[f"{agent}_steps_per_s"] = sps
        result[f"{agent}_projected_300k_min"] = 300_000 / sps / 60
        print(f"{agent}: {sps:.0f} steps/s -> 300k steps in {300_000 / sps / 60:.1f} min")
    result["bayes_det_time_ratio"] = result["det_steps_per_s"] / result["bayes_steps_per_s"]
    result["targets"] = {"bayes_300k_min": 10, "det_300k_min": 5, "ratio": 2.0}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
