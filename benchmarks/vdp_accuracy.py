"""VDP's propagated moments against a Monte Carlo over weight samples, on trained Bayes actors.

For each trained Bayes actor (``--checkpoints``), on real circuit2 frames, clean and with
the robustness study's Gaussian noise (``--sigmas``), this compares what the VDP forward
pass returns (one pass: the logits' Gaussian before the softmax, ``actor.net[:-1]``, and
the first-order softmax's Gaussian after it) with a Monte Carlo over the same weight
posterior (:mod:`activeslam.vdp.monte_carlo`: W = M + sqrt(softplus(rho)) eps in every
variational layer, the deterministic mean path run with W in eval mode, ``--samples``
draws per frame). The input frame is fixed: the only randomness is the weights'.

Frames (:func:`collect_frames`): ``ROBOTS`` robots of an ``ActiveSLAMVectorEnv`` in
circuit2 with ``spawn="random"`` (a free cell >= 0.4 m from obstacles, uniform yaw),
reset with ``seed=--seed`` (robot i seeded ``seed + i``), each driven greedily by the
actor being measured (argmax of its mean probabilities, mean-only forward); every
``STRIDE``-th step's observations of all robots are kept (the reset frame first) until
``--frames`` frames. A robot that collides is reset by the env's autoreset to a new random
spawn from its own stream. Noisy frames: the same frames plus N(0, sigma^2) per pixel
(``activeslam.robustness.perturbations`` "gaussian", no clipping), frame i's noise drawn
from ``default_rng([seed, NOISE_SALT, i])``, the same draw for every sigma (so the
sigma = 0.5 frame is the sigma = 0.1 frame's noise times 5).

Per frame, with a_hat = argmax of the VDP mean probabilities:

* ``p_ahat``: the mean probability of a_hat (VDP: softmax of the logits' mean; MC: E[p]);
* ``var_ahat``: Sigma[a_hat, a_hat], the variance of the softmax output at a_hat (the
  thesis's "Variance");
* ``trace``: tr Sigma;
* ``logit_var_ahat``: the variance of logit a_hat (before the softmax), S[a_hat, a_hat];
* ``logit_trace``: tr S.

The VDP softmax is applied in float64 to the (float32) logits' Gaussian, so that the
comparison measures the first-order rule and not float32's floor (``unresolved`` gives the
share of frames where the float32 actor's Sigma[a_hat, a_hat] is at the floor). The MC
probabilities are the float64 softmax of each draw's logits.

Over frames, per (network, noise level, quantity) and pooled over networks: the median of
the MC values, the median VDP/MC ratio, the median relative error |VDP - MC| / MC, the
median MC relative standard error (SE / MC; SE of a variance = sd of the squared
deviations / sqrt(N), of a trace = sd of the summed squared deviations / sqrt(N)), the
bias mean(VDP - MC) with its MC standard error sqrt(sum SE^2) / frames and z = bias / SE,
the share of frames with |VDP - MC| > 3 SE, the Spearman rank correlation of VDP against
MC across frames, and that of the two halves of the MC samples against each other (how
well the MC ranks its own frames: the noise ceiling of the first). ``agreement``: share of
frames where argmax E_MC[p] = a_hat.

Softmax rules (``softmax_rules``, Sigma[a_hat, a_hat] only): the first-order rule of the
VDP layer (``taylor``), the unscented transform (``unscented``: Julier & Uhlmann, 2n = 6
sigma points mean +- sqrt(n) (columns of a square root of the covariance), weights 1/(2n))
and the exact moments of the softmax of the Gaussian (``gaussian``: ``GAUSSIAN_DRAWS``
draws), each applied to VDP's logit Gaussian (``vdp/...``) and to the Gaussian with the MC
logits' own mean and covariance (``mc/...``: the softmax rule's error alone; its bias / SE
is not a test, as it reuses the MC draws). ``--layers``: for the first checkpoint's clean
frames, the median over elements of VDP variance / MC variance after every layer of the
unfused network (a second MC, same sample count), which locates where the two part.

Activation rules (``--activations``, the issue's "exact-moment ReLU in place of the
first-order ELU"): ``elu`` measures the trained network as it is (first-order ELU, eq 3.5).
``relu`` and ``exact-relu`` put a ReLU in place of every ELU of the same trained weights,
propagated by the first-order rule (``VDPReLU``) or by the exact rectified-Gaussian
moments (``VDPExactReLU``), refit the batch-norm statistics on the clean frames (those of
the ELU outputs put the ReLU network's logits some 1000x off scale), and measure that ReLU
network against its own Monte Carlo (the same weight draws, ReLU on the mean path): how
much of VDP's error is the activation rule's. A ReLU network is not the trained policy, so
its rows are labelled ``<noise> / <activation>``. The head already carries the full covariance: the last conv is 1 x 1, so
the 128 features enter ``VDPFlatten(full=True)`` and the FC layer's 3 x 3 output
covariance is full; the features' covariance is diagonal because every conv rule is.

    OMP_NUM_THREADS=1 python benchmarks/vdp_accuracy.py [--checkpoints A,B] [--frames 100]
        [--samples 300] [--sigmas 0.1,0.5] [--seed 0] [--quick] [--layers]
        [--activations elu,relu,exact-relu]

``--quick``: 16 frames, 50 samples (a smoke run). Prints the Markdown tables, then one
JSON line with every figure.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "src" / "activeslam" / "models"
DEFAULT_CHECKPOINTS = (
    "src/activeslam/models/original/bayes",
    "src/activeslam/models/zoo/bayes/seed0",
    "src/activeslam/models/zoo/bayes/seed1",
    "src/activeslam/models/zoo/bayes/seed2",
)
ROBOTS = 10
"""Robots driven at once (each from its own seeded random spawn)."""
STRIDE = 4
"""Every STRIDE-th step's frames are kept (consecutive frames are nearly equal)."""
QUANTITIES = ("p_ahat", "var_ahat", "trace", "logit_var_ahat", "logit_trace")
ACTIVATIONS = ("elu", "relu", "exact-relu")
LABELS = {
    "p_ahat": "mu[a_hat]",
    "var_ahat": "Sigma[a_hat,a_hat]",
    "trace": "tr Sigma",
    "logit_var_ahat": "S[a_hat,a_hat] (logit)",
    "logit_trace": "tr S (logits)",
}
METRICS = (
    "mc_median",
    "ratio_median",
    "rel_err_median",
    "mc_rel_se_median",
    "bias",
    "bias_se",
    "bias_z",
    "outside_3se",
    "spearman",
    "spearman_mc_halves",
)


def label_of(checkpoint: str | Path) -> str:
    """A short name: the path under src/activeslam/models (``bayes``, ``zoo/bayes/seed0``)."""
    p = Path(checkpoint).resolve()
    try:
        return p.relative_to(MODELS).as_posix()
    except ValueError:
        return str(checkpoint)


def resolve(checkpoint: str) -> Path:
    p = Path(checkpoint)
    return p if p.is_absolute() or p.exists() else ROOT / p


# ---------------------------------------------------------------------------- frames
def collect_frames(actor, n: int, seed: int) -> torch.Tensor:
    """(n, 1, 32, 32) clean circuit2 depth frames seen by the greedy actor (module docstring)."""
    from activeslam.agents import ActorPolicy
    from activeslam.envs import ActiveSLAMVectorEnv

    robots = min(ROBOTS, n)
    policy = ActorPolicy(actor, "greedy", variance=False)
    env = ActiveSLAMVectorEnv(robots, world="circuit2", spawn="random")
    frames: list[np.ndarray] = []
    obs, _ = env.reset(seed=seed)
    step = 0
    while True:
        if step % STRIDE == 0:
            frames.extend(np.asarray(obs, dtype=np.float32).copy())
            if len(frames) >= n:
                break
        obs, *_ = env.step(policy.act(obs).actions)
        step += 1
    env.close()
    return torch.from_numpy(np.stack(frames[:n]))


def add_noise(x: torch.Tensor, sigma: float, seed: int) -> torch.Tensor:
    """``x`` plus the robustness study's Gaussian noise (frame i: its own generator)."""
    from activeslam.robustness.perturbations import make_perturbation
    from activeslam.seeding import NOISE_SALT

    rngs = [np.random.default_rng([seed, NOISE_SALT, i]) for i in range(len(x))]
    noisy, _ = make_perturbation("gaussian", sigma)(None, x, rngs)
    return noisy


# ---------------------------------------------------------------------------- moments
def vdp_values(actor, x: torch.Tensor) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Per-frame VDP values of every quantity, a_hat and the float32 floor flag."""
    from activeslam.vdp import Gaussian

    with torch.no_grad():
        logits = actor.net[:-1](x)
        probs32 = actor.net[-1](logits)
        lg64 = Gaussian(logits.mean.double(), cov=logits.cov.double())
        probs = actor.net[-1](lg64)
    a = probs.mean.argmax(-1)
    idx = torch.arange(len(x))
    vals = {
        "p_ahat": probs.mean[idx, a],
        "var_ahat": probs.cov[idx, a, a],
        "trace": probs.cov.diagonal(dim1=-2, dim2=-1).sum(-1),
        "logit_var_ahat": lg64.cov[idx, a, a],
        "logit_trace": lg64.cov.diagonal(dim1=-2, dim2=-1).sum(-1),
    }
    unresolved = probs32.unresolved()[idx, a]
    return {k: v.numpy() for k, v in vals.items()}, a.numpy(), unresolved.numpy()


def _var_est(d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Unbiased variance estimate from deviations d (N, B) and its standard error."""
    n = d.shape[0]
    d2 = d * d
    return d2.sum(0) / (n - 1), d2.std(0) / math.sqrt(n)


def mc_estimates(logits: torch.Tensor, a: np.ndarray) -> dict[str, tuple[np.ndarray, ...]]:
    """Per-frame MC estimates and standard errors of every quantity from logit draws
    (N, B, A) (float64): {quantity: (estimate, SE)}."""
    idx = torch.arange(logits.shape[1])
    at = torch.as_tensor(a)
    probs = torch.softmax(logits, -1)
    out: dict[str, tuple[np.ndarray, ...]] = {}
    n = logits.shape[0]
    pa = probs[:, idx, at]
    out["p_ahat"] = (pa.mean(0), pa.std(0) / math.sqrt(n))
    for prefix, y in (("", probs), ("logit_", logits)):
        d = y - y.mean(0)
        out[f"{prefix}var_ahat"] = _var_est(d[:, idx, at])
        t = (d * d).sum(-1)
        out[f"{prefix}trace"] = (t.sum(0) / (n - 1), t.std(0) / math.sqrt(n))
    return {k: (v[0].numpy(), v[1].numpy()) for k, v in out.items()}


# ---------------------------------------------------------------------------- softmax rules
SOFTMAX_RULES = ("taylor", "unscented", "gaussian")
"""First-order (the VDP layer), unscented transform, the exact moments of the softmax of
the Gaussian (``GAUSSIAN_DRAWS`` draws)."""
LOGIT_SOURCES = ("vdp", "mc")
"""Whose logit Gaussian the softmax rule is applied to: VDP's, or the MC logits' own mean
and covariance (isolates the softmax rule's error from the network's)."""
GAUSSIAN_DRAWS = 4000


def softmax_cov(mean: torch.Tensor, cov: torch.Tensor, rule: str, gen: torch.Generator):
    """Cov[softmax(z)] (B, A, A) for z ~ N(mean (B, A), cov (B, A, A)), float64."""
    from activeslam.vdp import Gaussian, VDPSoftmax

    if rule == "taylor":
        return VDPSoftmax()(Gaussian(mean, cov=cov)).cov
    if rule == "unscented":
        # Julier & Uhlmann: 2n points mean +- sqrt(n) (columns of a square root of cov),
        # weights 1/(2n) (kappa = 3 - n = 0 for n = 3 logits)
        n = mean.shape[-1]
        evals, evecs = torch.linalg.eigh(cov)
        root = evecs * evals.clamp_min(0).sqrt().unsqueeze(-2)  # cov = root root^T
        offs = math.sqrt(n) * root.transpose(-1, -2)  # (B, n, n): row i = i-th column
        pts = torch.cat([mean.unsqueeze(-2) + offs, mean.unsqueeze(-2) - offs], -2)
        p = torch.softmax(pts, -1)  # (B, 2n, A)
        d = p - p.mean(-2, keepdim=True)
        return d.transpose(-1, -2) @ d / (2 * n)
    if rule == "gaussian":
        evals, evecs = torch.linalg.eigh(cov)
        root = evecs * evals.clamp_min(0).sqrt().unsqueeze(-2)
        eps = torch.randn((GAUSSIAN_DRAWS, *mean.shape), generator=gen, dtype=mean.dtype)
        z = mean + (root @ eps.unsqueeze(-1)).squeeze(-1)
        p = torch.softmax(z, -1)
        d = p - p.mean(0)
        return torch.einsum("nbi,nbj->bij", d, d) / (GAUSSIAN_DRAWS - 1)
    raise ValueError(f"unknown softmax rule {rule!r}")


# ---------------------------------------------------------------------------- layer by layer
def layer_ratios(actor, x: torch.Tensor, samples: int, gen: torch.Generator) -> list[dict]:
    """Per layer of the (unfused) network before the softmax: the median over elements of
    VDP variance / MC variance, the ratio of their totals, the share of elements where VDP
    is below half the MC variance, and (feature maps) the median MC correlation of
    horizontally adjacent pixels of a channel, which VDP's diagonal rule takes as 0."""
    from torch.func import functional_call

    from activeslam.vdp import VDPDropout, VDPFlatten, mean_only
    from activeslam.vdp.monte_carlo import sample_weights

    net = actor.net
    fuse = net.fuse
    net.fuse = False
    try:
        layers = list(net)[:-1]
        with torch.no_grad():
            g, vdp = x, []
            for m in layers:
                g = m(g)
                vdp.append(g.diag().double())
        s1 = [torch.zeros_like(v) for v in vdp]
        s2 = [torch.zeros_like(v) for v in vdp]
        s12 = [torch.zeros_like(v[..., 1:]) if v.dim() == 4 else None for v in vdp]
        for _ in range(samples):
            w = sample_weights(net, gen)
            h = x
            with torch.no_grad(), mean_only():
                for i, m in enumerate(layers):
                    sub = {
                        k.split(".", 1)[1]: v for k, v in w.items() if k.split(".", 1)[0] == str(i)
                    }
                    h = functional_call(m, sub, (h,)) if sub else m(h)
                    hm = h.mean.double()
                    s1[i] += hm
                    s2[i] += hm * hm
                    if s12[i] is not None:
                        s12[i] += hm[..., 1:] * hm[..., :-1]
    finally:
        net.fuse = fuse
    rows = []
    for i, m in enumerate(layers):
        if isinstance(m, VDPDropout | VDPFlatten):
            continue
        mean = s1[i] / samples
        var = (s2[i] / samples - mean * mean).clamp_min(0)
        mc = (var * samples / (samples - 1)).flatten()
        v = vdp[i].flatten()
        ok = mc > 0
        r = v[ok] / mc[ok]
        row = {
            "layer": i,
            "module": type(m).__name__,
            "median_ratio": float(r.median()),
            "total_ratio": float(v.sum() / mc.sum()),
            "below_half": float((r < 0.5).double().mean()),
        }
        if s12[i] is not None and s12[i].shape[-1] > 0:  # maps wider than one pixel
            cov = s12[i] / samples - mean[..., 1:] * mean[..., :-1]
            sd = (var[..., 1:] * var[..., :-1]).sqrt()
            both = sd > 0
            row["adjacent_corr"] = float((cov[both] / sd[both]).median())
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------- statistics
def _finite(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def summarize(vdp: np.ndarray, mc: np.ndarray, se: np.ndarray, h1: np.ndarray, h2: np.ndarray):
    """The metrics over frames (module docstring) of one quantity."""
    from scipy.stats import spearmanr

    tiny = np.finfo(np.float64).tiny
    diff = vdp - mc
    denom = np.maximum(mc, tiny)
    bias_se = float(np.sqrt((se * se).sum()) / len(mc))
    bias = float(diff.mean())
    return {
        "mc_median": float(np.median(mc)),
        "vdp_median": float(np.median(vdp)),
        "ratio_median": float(np.median(vdp / denom)),
        "rel_err_median": float(np.median(np.abs(diff) / denom)),
        "mc_rel_se_median": float(np.median(se / denom)),
        "bias": bias,
        "bias_se": bias_se,
        "bias_z": bias / bias_se if bias_se > 0 else (0.0 if bias == 0 else math.inf),
        "outside_3se": float((np.abs(diff) > 3 * se).mean()),
        "spearman": _finite(spearmanr(vdp, mc).statistic),
        "spearman_mc_halves": _finite(spearmanr(h1, h2).statistic),
    }


def _sig(v) -> float | None:
    """4 significant digits (JSON size), None stays None."""
    if v is None or not math.isfinite(v):
        return _finite(v) if v is not None else None
    return float(f"{v:.4g}")


def _rounded(d):
    if isinstance(d, dict):
        return {k: _rounded(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_rounded(v) for v in d]
    if isinstance(d, float):
        return _sig(d)
    return d


# ---------------------------------------------------------------------------- the run
def measure(actor, x: torch.Tensor, samples: int, seed: int) -> dict:
    """Per-frame arrays for one network on the frames ``x`` (all conditions stacked)."""
    from activeslam.vdp.monte_carlo import monte_carlo

    vdp, a, unresolved = vdp_values(actor, x)
    gen = torch.Generator().manual_seed(seed)
    logits = monte_carlo(actor.net[:-1], x, samples, gen).double()  # (N, B, A)
    full = mc_estimates(logits, a)
    half1 = mc_estimates(logits[0::2], a)
    half2 = mc_estimates(logits[1::2], a)
    agree = (torch.softmax(logits, -1).mean(0).argmax(-1).numpy() == a).astype(float)
    with torch.no_grad():
        lg = actor.net[:-1](x)
    d = logits - logits.mean(0)
    moments = {
        "vdp": (lg.mean.double(), lg.cov.double()),
        "mc": (logits.mean(0), torch.einsum("nbi,nbj->bij", d, d) / (samples - 1)),
    }
    idx = torch.arange(len(x))
    rules = {}
    for src in LOGIT_SOURCES:
        for rule in SOFTMAX_RULES:
            cov = softmax_cov(*moments[src], rule, gen)
            rules[f"{src}/{rule}"] = cov[idx, torch.as_tensor(a), torch.as_tensor(a)].numpy()
    return {
        "rules": rules,
        "vdp": vdp,
        "mc": {k: v[0] for k, v in full.items()},
        "se": {k: v[1] for k, v in full.items()},
        "h1": {k: v[0] for k, v in half1.items()},
        "h2": {k: v[0] for k, v in half2.items()},
        "agree": agree,
        "unresolved": unresolved.astype(float),
    }


def with_activation(actor, kind: str, frames: torch.Tensor):
    """``actor`` itself for ``elu``; else a copy whose every ``VDPELU`` is a ``VDPReLU``
    (``relu``: first order) or a ``VDPExactReLU`` (``exact-relu``), run unfused, with its
    batch-norm statistics refitted on ``frames`` (the ELU's no longer fit)."""
    import copy

    from activeslam.vdp import VDPELU, VDPExactReLU, VDPReLU, mean_only

    if kind == "elu":
        return actor
    swapped = copy.deepcopy(actor)
    net = swapped.net
    for name, m in list(net.named_children()):
        if isinstance(m, VDPELU):
            setattr(net, name, VDPReLU() if kind == "relu" else VDPExactReLU())
    net.fuse = False
    for m in [m for m in net.modules() if isinstance(m, torch.nn.BatchNorm2d)]:
        m.reset_running_stats()  # one at a time, in order: each fits its input as the
        m.momentum = None  # finished (eval-mode) network feeds it; the plain batch average
        m.train()
        with torch.no_grad(), mean_only():
            net(frames)
        m.eval()
    return swapped


def _slice(per: dict, sl: slice) -> dict:
    out = {}
    for k, v in per.items():
        out[k] = {q: a[sl] for q, a in v.items()} if isinstance(v, dict) else v[sl]
    return out


def _concat(parts: list[dict]) -> dict:
    out = {}
    for k, v in parts[0].items():
        if isinstance(v, dict):
            out[k] = {q: np.concatenate([p[k][q] for p in parts]) for q in v}
        else:
            out[k] = np.concatenate([p[k] for p in parts])
    return out


def condition_summary(per: dict) -> dict:
    res = {
        q: summarize(per["vdp"][q], per["mc"][q], per["se"][q], per["h1"][q], per["h2"][q])
        for q in QUANTITIES
    }
    q = "var_ahat"
    res["softmax_rules"] = {
        r: summarize(v, per["mc"][q], per["se"][q], per["h1"][q], per["h2"][q])
        for r, v in per["rules"].items()
    }
    res["agreement"] = float(per["agree"].mean())
    res["unresolved"] = float(per["unresolved"].mean())
    return res


def run(
    checkpoints: list[str],
    frames: int,
    samples: int,
    sigmas: list[float],
    seed: int,
    layers: bool = False,
    activations: tuple[str, ...] = ("elu",),
):
    from activeslam.agents import load_actor
    from activeslam.seeding import derive_seed, label_key

    noises = ["clean"] + [f"sigma={s:g}" for s in sigmas]
    conditions = [n if a == "elu" else f"{n} / {a}" for a in activations for n in noises]
    networks: dict[str, dict] = {}
    per_cond: dict[str, list[dict]] = {c: [] for c in conditions}
    seconds: dict[str, float] = {}
    per_layer: list[dict] | None = None
    for ckpt in checkpoints:
        t0 = time.perf_counter()
        label = label_of(resolve(ckpt))
        actor = load_actor(resolve(ckpt))
        if not actor.bayesian:
            raise SystemExit(f"{ckpt}: not a Bayes actor (no weight posterior)")
        clean = collect_frames(actor, frames, seed)  # the trained (ELU) policy's frames
        x = torch.cat([clean] + [add_noise(clean, s, seed) for s in sigmas])
        networks[label] = {}
        for k, act in enumerate(activations):
            per = measure(
                with_activation(actor, act, clean), x, samples, derive_seed(seed, label_key(label))
            )
            for i, c in enumerate(conditions[k * len(noises) : (k + 1) * len(noises)]):
                part = _slice(per, slice(i * frames, (i + 1) * frames))
                per_cond[c].append(part)
                networks[label][c] = condition_summary(part)
        if layers and per_layer is None:
            gen = torch.Generator().manual_seed(derive_seed(seed, label_key(label), 1))
            per_layer = layer_ratios(actor, clean, samples, gen)
        seconds[label] = time.perf_counter() - t0
        print(f"{label}: {seconds[label]:.1f} s", file=sys.stderr, flush=True)
    pooled = {c: condition_summary(_concat(parts)) for c, parts in per_cond.items()}
    return conditions, networks, pooled, seconds, per_layer


# ---------------------------------------------------------------------------- output
def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if v == 0 or 1e-3 <= abs(v) < 1e4:
        return f"{v:.3g}"
    return f"{v:.2e}"


def markdown_table(rows: list[tuple[str, dict]], first: str) -> str:
    head = (
        f"| {first} | quantity | MC median | VDP/MC median | median rel err | "
        "median MC rel SE | bias (VDP-MC) | bias / SE | frames > 3 SE | Spearman | "
        "MC halves Spearman |"
    )
    lines = [head, "|" + "---|" * 11]
    for name, cond in rows:
        for q in QUANTITIES:
            m = cond[q]
            lines.append(
                f"| {name} | {LABELS[q]} | {_fmt(m['mc_median'])} | {_fmt(m['ratio_median'])} | "
                f"{_fmt(m['rel_err_median'])} | {_fmt(m['mc_rel_se_median'])} | "
                f"{_fmt(m['bias'])} | {_fmt(m['bias_z'])} | {_fmt(m['outside_3se'])} | "
                f"{_fmt(m['spearman'])} | {_fmt(m['spearman_mc_halves'])} |"
            )
    return "\n".join(lines)


def rules_table(pooled: dict, conditions: list[str]) -> str:
    lines = [
        "| noise | logits from | softmax rule | rule/MC median | median rel err | Spearman |",
        "|" + "---|" * 6,
    ]
    for c in conditions:
        for key, m in pooled[c]["softmax_rules"].items():
            src, rule = key.split("/")
            lines.append(
                f"| {c} | {'VDP' if src == 'vdp' else 'MC moments'} | {rule} | "
                f"{_fmt(m['ratio_median'])} | {_fmt(m['rel_err_median'])} | "
                f"{_fmt(m['spearman'])} |"
            )
    return "\n".join(lines)


def layers_table(rows: list[dict]) -> str:
    lines = [
        "| layer | module | median VDP/MC var | total VDP/MC var | elements VDP < MC/2 | "
        "MC corr. of adjacent pixels |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['layer']} | {r['module']} | {_fmt(r['median_ratio'])} | "
            f"{_fmt(r['total_ratio'])} | {_fmt(r['below_half'])} | "
            f"{_fmt(r.get('adjacent_corr'))} |"
        )
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--checkpoints",
        default=",".join(DEFAULT_CHECKPOINTS),
        help="comma list of Bayes checkpoints",
    )
    parser.add_argument("--frames", type=int, default=None, help="frames per network (100)")
    parser.add_argument("--samples", type=int, default=None, help="weight draws per frame (300)")
    parser.add_argument("--sigmas", default="0.1,0.5", help="Gaussian noise levels [m], comma list")
    parser.add_argument("--seed", type=int, default=0, help="seed of spawns, noise and weights")
    parser.add_argument("--quick", action="store_true", help="16 frames, 50 samples (smoke run)")
    parser.add_argument(
        "--layers",
        action="store_true",
        help="also the layer-by-layer variance ratio (first checkpoint, clean frames)",
    )
    parser.add_argument(
        "--activations",
        default="elu",
        help=f"comma list of {', '.join(ACTIVATIONS)}: the trained ELU network, and the same "
        "weights with ReLU by the first-order or the exact-moment rule",
    )
    return parser


def _checked(parser: argparse.ArgumentParser, args: argparse.Namespace) -> dict:
    """The run's sizes from ``args``; a bad one is the parser's one-line error (exit 2)."""
    activations = tuple(a.strip() for a in args.activations.split(",") if a.strip())
    if not activations or any(a not in ACTIVATIONS for a in activations):
        parser.error(f"--activations: expected a comma list of {', '.join(ACTIVATIONS)}")
    if len(set(activations)) < len(activations):
        parser.error(f"--activations: {args.activations!r} names one twice")
    frames = args.frames if args.frames is not None else (16 if args.quick else 100)
    samples = args.samples if args.samples is not None else (50 if args.quick else 300)
    try:
        sigmas = [float(s) for s in args.sigmas.split(",") if s.strip()]
    except ValueError:
        parser.error(f"--sigmas: not a comma list of numbers: {args.sigmas!r}")
    checkpoints = [c for c in args.checkpoints.split(",") if c.strip()]
    if frames < 3 or samples < 4 or not checkpoints or any(not s > 0 for s in sigmas):
        parser.error("need --frames >= 3, --samples >= 4, a checkpoint and sigmas > 0")
    return dict(checkpoints=checkpoints, frames=frames, samples=samples, sigmas=sigmas,
                activations=activations)  # fmt: skip


def _print_tables(conditions, networks, pooled, per_layer, frames: int, samples: int) -> None:
    print(f"## pooled over {len(networks)} network(s), {frames} frames each, {samples} draws\n")
    print(markdown_table([(c, pooled[c]) for c in conditions], "noise"))
    print(
        "\n| noise | argmax E_MC[p] = a_hat | float32 Sigma[a_hat,a_hat] at floor |\n|---|---|---|"
    )
    for c in conditions:
        print(f"| {c} | {pooled[c]['agreement']:.3f} | {pooled[c]['unresolved']:.3f} |")
    print("\n## Sigma[a_hat,a_hat] by softmax rule, pooled\n")
    print(rules_table(pooled, conditions))
    if per_layer is not None:
        print(f"\n## layer by layer ({next(iter(networks))}, clean frames)\n")
        print(layers_table(per_layer))
    print("\n## per network\n")
    rows = [(f"{n} / {c}", networks[n][c]) for n in networks for c in conditions]
    print(markdown_table(rows, "network / noise"))


def main(argv: list[str] | None = None) -> dict:
    parser = _parser()
    args = parser.parse_args(argv)
    size = _checked(parser, args)
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    conditions, networks, pooled, seconds, per_layer = run(
        size["checkpoints"], size["frames"], size["samples"], size["sigmas"], args.seed,
        args.layers, size["activations"],
    )  # fmt: skip
    total = time.perf_counter() - t0
    _print_tables(conditions, networks, pooled, per_layer, size["frames"], size["samples"])
    res = {
        "benchmark": "vdp_accuracy",
        "command": "python benchmarks/vdp_accuracy.py "
        + " ".join(argv if argv is not None else sys.argv[1:]),
        "checkpoints": list(networks),
        "frames": size["frames"],
        "samples": size["samples"],
        "sigmas": size["sigmas"],
        "activations": list(size["activations"]),
        "seed": args.seed,
        "quick": args.quick,
        "threads": 1,
        "torch": torch.__version__,
        "seconds": round(total, 1),
        "seconds_per_network": {k: round(v, 1) for k, v in seconds.items()},
        "pooled": _rounded(pooled),
        "networks": _rounded(networks),
    }
    if per_layer is not None:
        res["layers"] = _rounded(per_layer)
    print(json.dumps(res))
    return res


if __name__ == "__main__":
    main()
