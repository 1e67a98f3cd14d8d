"""Ranges of every reward preset's terms on typical epochs (issue 20).

Runs ``--robots`` robots for ``--steps`` steps (one thesis epoch: 1500) on ``--world`` with
the frontier explorer and with uniform random actions (``activeslam.policy`` baselines
through ``activeslam.rollout.Rollout`` on ``ActiveSLAMVectorEnv``, env preset
``exploration``), records each term of each preset per valid step (autoreset steps
left out) and prints their percentiles (1, 5, 50, 95, 99), saves histograms to ``--out``
(PNG, matplotlib) and prints one final JSON line with the percentiles.

The exploration terms are read from the env's info (``reward_cells``,
``reward_uncertainty``, ``reward_collision``, ``reward_loop_closure``); the thesis terms
are computed from the same steps (``thesis_terms`` of the step's collision, action and
D-opt), since the policies here do not depend on the reward. Used to choose the
exploration preset's scales (``RewardConfig.new_area_scale``, ``d_opt_scale``) so that
each term spans about [0, 1] or [-1, 1]; the measured ranges are in
``activeslam.envs.reward.exploration_terms`` and docs/envs.md.

    python benchmarks/reward_ranges.py [--quick] [--robots 4] [--steps 1500]
        [--world circuit2] [--seed 0] [--out runs/reward_ranges.png]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

PERCENTILES = (1, 5, 50, 95, 99)
POLICIES = ("frontier", "random")


def _policy(name: str):
    from activeslam.policy import FrontierPolicy, RandomPolicy

    return FrontierPolicy() if name == "frontier" else RandomPolicy()


def run_policy(name: str, robots: int, steps: int, world: str, seed: int) -> dict:
    """Per-step terms {preset: {term: (valid steps,) array}} of one policy's run."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.envs.reward import REWARD_PRESETS, RewardConfig, RewardInputs, thesis_terms
    from activeslam.rollout import Rollout
    from activeslam.sim import THESIS_ACTIONS

    env = ActiveSLAMVectorEnv(robots, world=world, max_episode_steps=steps, reward="exploration")
    thesis_cfg = RewardConfig()
    rollout = Rollout(env, _policy(name))
    rollout.reset(seed=seed)
    rows: dict[str, dict[str, list]] = {p: {t: [] for t in REWARD_PRESETS[p].terms}
                                        for p in ("thesis", "exploration")}  # fmt: skip
    rows["thesis"]["reward"], rows["exploration"]["reward"] = [], []
    counts = {"steps": 0, "collisions": 0, "loop_closures": 0, "keyframes": 0}
    t0 = time.perf_counter()
    for step in rollout.run(steps):
        v = np.asarray(step.valid, dtype=bool)
        info = step.info
        collided = np.asarray(info["collided"], dtype=bool)
        th = thesis_terms(
            RewardInputs(collided, THESIS_ACTIONS.is_turn(step.choice.actions), info["d_opt"]),
            thesis_cfg,
        )
        for t in REWARD_PRESETS["thesis"].terms:
            rows["thesis"][t].append(th[t][v])
        rows["thesis"]["reward"].append((th["base"] + th["uncertainty"])[v])
        for t in REWARD_PRESETS["exploration"].terms:
            rows["exploration"][t].append(np.asarray(info[f"reward_{t}"])[v])
        rows["exploration"]["reward"].append(np.asarray(step.reward)[v])
        counts["steps"] += int(v.sum())
        counts["collisions"] += int((collided & v).sum())
        counts["loop_closures"] += int((np.asarray(info["loop_closure"]) & v).sum())
        counts["keyframes"] += int((np.asarray(info["keyframe"]) & v).sum())
    env.close()
    out = {p: {t: np.concatenate(x) for t, x in terms.items()} for p, terms in rows.items()}
    out["counts"] = counts
    out["seconds"] = time.perf_counter() - t0
    return out


def summarise(x: np.ndarray) -> dict:
    pct = np.percentile(x, PERCENTILES) if x.size else np.full(len(PERCENTILES), np.nan)
    out = {f"p{p}": round(float(v), 4) for p, v in zip(PERCENTILES, pct, strict=True)}
    out.update(
        min=round(float(x.min()), 4), max=round(float(x.max()), 4),
        mean=round(float(x.mean()), 4), nonzero=round(float(np.mean(x != 0)), 4),
        saturated=round(float(np.mean(np.abs(x) >= 1.0)), 4),
    )  # fmt: skip
    return out


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(p, t) for p in ("thesis", "exploration") for t in results[POLICIES[0]][p]]
    cols = 4
    rows = -(-len(panels) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, (preset, term) in zip(axes.ravel(), panels, strict=False):
        data = [results[pol][preset][term] for pol in POLICIES]
        lo = min(float(d.min()) for d in data)
        hi = max(float(d.max()) for d in data)
        bins = np.linspace(lo, hi if hi > lo else lo + 1.0, 41)
        for pol, d in zip(POLICIES, data, strict=True):
            ax.hist(d, bins=bins, alpha=0.5, label=pol)
        ax.set_yscale("log")
        ax.set_title(f"{preset}: {term}")
        ax.set_xlabel("per-step value")
    for ax in axes.ravel()[len(panels) :]:
        ax.axis("off")
    axes[0, 0].legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--world", default="circuit2")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="runs/reward_ranges.png")
    ap.add_argument("--quick", action="store_true", help="2 robots x 150 steps")
    args = ap.parse_args(argv)
    if args.quick:
        args.robots, args.steps = 2, 150
    results = {pol: run_policy(pol, args.robots, args.steps, args.world, args.seed)
               for pol in POLICIES}  # fmt: skip
    summary: dict = {}
    for pol in POLICIES:
        res = results[pol]
        print(f"{pol}: {res['counts']} in {res['seconds']:.1f} s")
        for preset in ("thesis", "exploration"):
            for term, x in res[preset].items():
                s = summarise(x)
                summary.setdefault(preset, {}).setdefault(term, {})[pol] = s
                pct = " ".join(f"{s[f'p{p}']:9.4f}" for p in PERCENTILES)
                print(f"  {preset:11s} {term:13s} p1/5/50/95/99 {pct}   "
                      f"min {s['min']:.4f} max {s['max']:.4f} nonzero {s['nonzero']:.3f} "
                      f"|x|>=1 {s['saturated']:.4f}")  # fmt: skip
    plot(results, Path(args.out))
    print(f"histograms: {args.out}")
    line = {
        "bench": "reward_ranges", "quick": args.quick, "world": args.world,
        "robots": args.robots, "steps": args.steps, "seed": args.seed,
        "counts": {pol: results[pol]["counts"] for pol in POLICIES},
        "percentiles": summary,
    }  # fmt: skip
    print(json.dumps(line))
    return line


if __name__ == "__main__":
    main()
