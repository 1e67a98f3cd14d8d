"""Immerkær's sigma_hat as the VDP input variance, and as a detector, on the shipped Bayes actor.

Frames: ``ROBOTS`` robots of an ``ActiveSLAMVectorEnv`` in circuit2 (``spawn="random"``,
reset with ``--seed``) driven by uniformly random actions (``default_rng(--seed)``); every
``STRIDE``-th step's observations are kept until ``--frames`` frames. Noisy frames: the same
frames plus the robustness study's Gaussian noise (``make_perturbation("gaussian", sigma)``,
no clipping), frame i's noise from ``default_rng([seed, NOISE_SALT, i])``.

Per sigma: the mean of Sigma[a_hat, a_hat] (a_hat = argmax mu) of
``ActorPolicy(actor)`` (a deterministic input) and ``ActorPolicy(actor,
input_noise="immerkaer")`` (input variance sigma_hat^2 per pixel), the mean sigma_hat, and,
for sigma > 0, the AUROC (``robustness.statistics.auroc``; negatives: the clean frames,
positives: the noisy ones) of both variances and of sigma_hat itself. ``rel_rise_f64``: the
median over frames of (var_in - var) / var with actor and frames in float64, which shows
how much of the input variance reaches Sigma below float32's resolution. The last line
printed is one JSON object.

    OMP_NUM_THREADS=1 python benchmarks/sigma_hat_vdp.py [--frames 512] [--seed 0]
        [--checkpoint src/activeslam/models/bayes]
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CHECKPOINT = ROOT / "src" / "activeslam" / "models" / "bayes"
SIGMAS = (0.0, 0.1, 0.2, 0.5)
ROBOTS = 16
STRIDE = 2


def collect_frames(n: int, seed: int) -> torch.Tensor:
    """(n, 1, 32, 32) circuit2 depth frames of randomly driven robots."""
    from activeslam.envs import ActiveSLAMVectorEnv

    env = ActiveSLAMVectorEnv(ROBOTS, world="circuit2", spawn="random")
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    frames, step = [obs], 0
    while sum(len(f) for f in frames) < n:
        obs, *_ = env.step(rng.integers(0, 3, ROBOTS))
        step += 1
        if step % STRIDE == 0:
            frames.append(obs)
    env.close()
    return torch.from_numpy(np.concatenate(frames)[:n].astype(np.float32))


def add_noise(x: torch.Tensor, sigma: float, seed: int) -> torch.Tensor:
    from activeslam.robustness import make_perturbation
    from activeslam.seeding import NOISE_SALT

    rngs = [np.random.default_rng([seed, NOISE_SALT, i]) for i in range(len(x))]
    return make_perturbation("gaussian", sigma)(None, x, rngs)[0]


def signals(actor, x: torch.Tensor) -> dict[str, np.ndarray]:
    """Per frame: variance without / with input noise, and sigma_hat."""
    from activeslam.agents import ActorPolicy

    plain = ActorPolicy(actor, signals=("variance", "sigma_hat")).act(x).signals
    noisy = ActorPolicy(actor, input_noise="immerkaer", signals=("variance",)).act(x).signals
    return {"var": plain["variance"], "var_in": noisy["variance"], "sigma_hat": plain["sigma_hat"]}


def rel_rise_f64(actor, x: torch.Tensor) -> float:
    """Median (var_in - var) / var in float64."""
    s = signals(copy.deepcopy(actor).double(), x.double())
    return float(np.median((s["var_in"] - s["var"]) / np.maximum(s["var"], 1e-300)))


def measure(actor, x: torch.Tensor, seed: int) -> list[dict]:
    from activeslam.robustness.statistics import auroc

    clean = signals(actor, x)
    rows = []
    for sigma in SIGMAS:
        xs = add_noise(x, sigma, seed)
        s = clean if sigma == 0 else signals(actor, xs)
        row = {"sigma": sigma, "var_mean": float(s["var"].mean())}
        row["var_in_mean"] = float(s["var_in"].mean())
        row["sigma_hat_mean"] = float(s["sigma_hat"].mean())
        row["frac_var_changed"] = float(np.mean(s["var_in"] != s["var"]))
        if sigma > 0:
            for k in ("var", "var_in", "sigma_hat"):
                row[f"auroc_{k}"] = auroc(clean[k], s[k])
        row["rel_rise_f64"] = rel_rise_f64(actor, xs)
        rows.append(row)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=512)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT))
    args = ap.parse_args()
    from activeslam.agents import load_actor

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    actor = load_actor(args.checkpoint)
    x = collect_frames(args.frames, args.seed)
    rows = measure(actor, x, args.seed)
    for r in rows:
        print(r)
    out = {"benchmark": "sigma_hat_vdp", "checkpoint": Path(args.checkpoint).name}
    out.update({"frames": len(x), "seed": args.seed, "levels": rows})
    out["seconds"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
