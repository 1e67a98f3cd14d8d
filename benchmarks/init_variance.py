"""The untrained Bayes actor's variances against the initial rho: where the first-order
VDP rule stops making sense at initialisation.

Each weight's posterior variance starts at s = softplus(rho_init). Through the actor's
ten VDP convolutions every layer adds about s * (|mu_in|^2 + tr Sigma_in) per unit and
passes the input covariance on (docs/vdp.md, "What each layer computes"), so the logit
covariance grows geometrically once s times the fan-in nears one. The first-order softmax
then returns J Sigma J^T, which no longer bounds a probability's variance by 1/4; at
1e6 float32 rounds the singular softmax covariance indefinite (the search's diverged
trials, docs/agents.md).

Frames: 16 robots drive circuit2 with uniformly random actions for ``--steps`` steps
(seed ``--seed``). For each rho the actor is built with torch seed 0 and run in eval
mode (its initial running statistics; no dropout draw), by VDP and by a Monte Carlo over
``--samples`` weight draws (``activeslam.vdp.monte_carlo``, the reference) of the
logits, each draw softmaxed. Per rho: the medians over frames and actions of the logit
variances and the softmax variances, VDP's and the Monte Carlo's, and the fraction of
frames whose VDP softmax variance exceeds 1/4. The last line printed is one JSON object.

    OMP_NUM_THREADS=1 python benchmarks/init_variance.py [--steps 8] [--samples 200]
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import torch

from activeslam.cli.parser import positive_int


def at_least_two(text: str) -> int:
    """A sample count >= 2 (a variance needs two draws)."""
    value = positive_int(text)
    if value < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: a variance needs at least 2 samples")
    return value


RHOS = (-9.0, -8.0, -6.9, -6.0, -5.5, -5.0, -4.5, -4.0)
"""The search space's initial rho range (-9 to -4), with the thesis code's -6.9."""


def random_frames(steps: int, seed: int, robots: int = 16) -> torch.Tensor:
    """(robots * steps, 1, 32, 32) depth frames of robots driving randomly in circuit2."""
    from activeslam.envs import ActiveSLAMVectorEnv

    env = ActiveSLAMVectorEnv(robots, world="circuit2")
    rng = np.random.default_rng(seed)
    try:
        obs, _ = env.reset(seed=seed)
        frames = [obs]
        for _ in range(steps - 1):
            obs, *_ = env.step(rng.integers(0, 3, robots))
            frames.append(obs)
    finally:
        env.close()
    return torch.from_numpy(np.concatenate(frames)).float()


def variances_at_init(x: torch.Tensor, rho: float, samples: int) -> dict[str, float]:
    """The untrained actor's logit and softmax variances on ``x`` (see module docstring)."""
    from activeslam.agents.actor import Actor
    from activeslam.agents.config import NetworkConfig
    from activeslam.vdp.monte_carlo import monte_carlo

    torch.manual_seed(0)
    actor = Actor("bayes", NetworkConfig(rho_init=rho)).eval()
    with torch.no_grad():
        logits = actor.net[:-1](x)
        probs = actor.net[-1](logits)
        draws = monte_carlo(actor.net[:-1], x, samples, torch.Generator().manual_seed(0))
    logit_var, prob_var = logits.diag().double(), probs.diag().double()
    return {
        "rho_init": rho,
        "weight_var": math.log1p(math.exp(rho)),
        "logit_var_median": float(logit_var.median()),
        "mc_logit_var_median": float(draws.double().var(0).median()),
        "softmax_var_median": float(prob_var.median()),
        "mc_softmax_var_median": float(draws.double().softmax(-1).var(0).median()),
        "frames_softmax_var_over_quarter": float((prob_var.amax(-1) > 0.25).double().mean()),
    }


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=positive_int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--samples", type=at_least_two, default=200)
    p.add_argument("--rhos", type=float, nargs="+", default=list(RHOS))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    x = random_frames(args.steps, args.seed)
    rows = [variances_at_init(x, rho, args.samples) for rho in args.rhos]
    for r in rows:
        print(f"rho {r['rho_init']:5.1f}  s {r['weight_var']:.2e}  logit var "
              f"{r['logit_var_median']:.3g} (MC {r['mc_logit_var_median']:.3g})  softmax var "
              f"{r['softmax_var_median']:.3g} (MC {r['mc_softmax_var_median']:.3g})  "
              f"frames > 1/4: {r['frames_softmax_var_over_quarter']:.0%}")  # fmt: skip
    out = {"benchmark": "init_variance", "frames": len(x), "seed": args.seed,
           "samples": args.samples, "rows": rows}  # fmt: skip
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
