"""The Bayes actor's logit variances on clean and on Gaussian-noise frames.

The VDP actor ends in a first-order softmax (``activeslam.vdp.softmax``). Before it,
the network gives a Gaussian over the logits: mean (B, A) and variances. This script
measures that pre-softmax Gaussian, so it shows whether the logit variances shrink or
grow when the frames carry noise.

Frames: the actor drives circuit2 greedily (argmax mu on the clean frame) from random
free spawns, ``SEGMENT`` steps per spawn (fewer if it collides), until ``--frames``
frames are collected; the env's spawns are seeded by ``--seed``. The noisy frames are
the same frames plus N(0, sigma^2) per pixel, the robustness study's perturbation
(``activeslam.robustness.perturbations``, Gaussian noise, no clipping), each frame
with its own generator seeded by (``--seed``, frame index).

Per set (clean, noisy), means over frames of: the variance of the argmax action's logit
(a_hat = argmax mu of that frame; also its median, as the frames near walls carry
variances of up to about 1000), the trace of the logit covariance, and Sigma[a_hat, a_hat]
after the softmax (the thesis's "Variance"). The last line printed is one JSON object.

    OMP_NUM_THREADS=1 python benchmarks/logit_variance.py [--frames 328] [--sigma 0.5]
        [--seed 0] [--checkpoint src/activeslam/models/bayes]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CHECKPOINT = ROOT / "src" / "activeslam" / "models" / "bayes"
SEGMENT = 41
"""Steps driven from one spawn (328 frames = 8 spawns)."""


def collect_frames(actor, n: int, seed: int) -> torch.Tensor:
    """(n, 1, 32, 32) clean depth frames seen by the greedy actor in circuit2."""
    from activeslam.agents import ActorPolicy
    from activeslam.envs import ActiveSLAMEnv

    policy = ActorPolicy(actor, "greedy", variance=False)
    env = ActiveSLAMEnv(world="circuit2", spawn="random")
    frames: list[np.ndarray] = []
    obs, _ = env.reset(seed=seed)
    steps = 0
    while len(frames) < n:
        frames.append(np.asarray(obs, dtype=np.float32).copy())
        action = int(policy.act(obs[None]).actions[0])
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        if terminated or truncated or steps == SEGMENT:
            obs, _ = env.reset()
            steps = 0
    env.close()
    return torch.from_numpy(np.stack(frames))


def add_noise(x: torch.Tensor, sigma: float, seed: int) -> torch.Tensor:
    """``x`` with the robustness study's Gaussian noise (one generator per frame)."""
    from activeslam.robustness.perturbations import make_perturbation

    rngs = [np.random.default_rng([seed, i]) for i in range(len(x))]
    noisy, _ = make_perturbation("gaussian", sigma)(None, x, rngs)
    return noisy


def logit_stats(actor, x: torch.Tensor) -> dict[str, float]:
    """Mean over frames of Var[logit a_hat] (and its median), tr Cov[logits] and
    Sigma[a_hat, a_hat]."""
    with torch.no_grad():
        logits = actor.net[:-1](x)  # the Gaussian before the VDP softmax
        probs = actor.net[-1](logits)
    var = logits.diag().double()
    a_hat = probs.mean.argmax(-1, keepdim=True)
    prob_var = probs.diag().double().gather(-1, a_hat)
    var_a = var.gather(-1, a_hat)
    return {
        "logit_var_argmax": float(var_a.mean()),
        "logit_var_argmax_median": float(var_a.median()),
        "logit_trace": float(var.sum(-1).mean()),
        "prob_var_argmax": float(prob_var.mean()),
    }


def run(frames: int, sigma: float, seed: int, checkpoint: str | Path) -> dict:
    """Collect the frames, measure both sets, print one line per set; the JSON result."""
    from activeslam.agents import load_actor

    actor = load_actor(checkpoint)
    if not actor.bayesian:
        raise SystemExit(f"{checkpoint}: not a Bayes actor (no logit variances)")
    clean = collect_frames(actor, frames, seed)
    noisy = add_noise(clean, sigma, seed)
    res: dict = {"frames": frames, "sigma": sigma, "seed": seed, "checkpoint": str(checkpoint)}
    for name, x in (("clean", clean), ("noisy", noisy)):
        stats = logit_stats(actor, x)
        print(
            f"{name:5s}: Var[logit a_hat] {stats['logit_var_argmax']:.4g} "
            f"(median {stats['logit_var_argmax_median']:.4g}), "
            f"tr Cov[logits] {stats['logit_trace']:.4g}, "
            f"Sigma[a_hat, a_hat] {stats['prob_var_argmax']:.4g}"
        )
        res.update({f"{name}_{k}": v for k, v in stats.items()})
    return res


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=328, help="frames to collect")
    parser.add_argument("--sigma", type=float, default=0.5, help="noise std [m]")
    parser.add_argument("--seed", type=int, default=0, help="seed of spawns and noise")
    parser.add_argument("--checkpoint", default=str(DEFAULT_CHECKPOINT), help="Bayes checkpoint")
    args = parser.parse_args(argv)
    if args.frames < 1 or not args.sigma >= 0:
        parser.error("--frames must be >= 1 and --sigma >= 0")
    torch.set_num_threads(1)
    res = run(args.frames, args.sigma, args.seed, args.checkpoint)
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
