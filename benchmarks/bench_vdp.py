"""Benchmark the thesis-code actor, VDP vs deterministic, on CPU with 2 threads.

    python benchmarks/bench_vdp.py [--quick] [--threads 2] [--clock wall|cpu]
        [--allocator tuned|default] [--variants fuse=off,conv=grouped,elu=autograd]
        [--mc-table]

Figures (milliseconds, medians over repeats):

* ``fwd_b{1,16}``: forward in eval mode under ``torch.no_grad`` (action selection);
* ``frozen_fwd_b{1,16}``: the same forward of the TorchScript export
  (:func:`activeslam.vdp.export.freeze`: traced, frozen), the inference path for a robot;
* ``fwdbwd_b{1,16}``: forward + backward (train mode at batch 16, eval mode at batch 1,
  where batch-norm cannot use batch statistics of 1x1 maps) of the actor loss: VDP
  0.5 * (NLL(onehot(a), mu, Sigma) + 1e-3 KL) (thesis code); DET cross-entropy.

``--variants`` also times the VDP actor with other implementations (see
:func:`apply_variant`); ``--mc-table`` prints the Monte Carlo error table of docs/vdp.md.
``--allocator tuned`` (default) runs under :func:`activeslam.allocator.tune_allocator`, as
the trainer, the CLI and evaluation do; ``default`` keeps glibc's settings (a library user's
script that does not call it).
The last line printed is one JSON object with all figures.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch
import torch.nn.functional as F

from activeslam.allocator import add_allocator_option, apply_allocator_option
from activeslam.vdp import (
    VDPELU,
    Gaussian,
    VDPConv2d,
    VDPExactReLU,
    VDPMaxPool2d,
    VDPReLU,
    VDPSigmoid,
    VDPSoftmax,
    VDPTanh,
    gaussian_nll,
    kl_divergence,
    thesis_code_actor,
)
from activeslam.vdp.export import freeze


def _medians_ms(steps: dict, repeats: int, inner: int, clock=time.perf_counter) -> dict:
    """Median ms per call of each step, timed round-robin so load changes hit all alike."""
    for fn in steps.values():
        for _ in range(max(3, inner)):
            fn()
    times: dict = {k: [] for k in steps}
    for _ in range(repeats):
        for k, fn in steps.items():
            t0 = clock()
            for _ in range(inner):
                fn()
            times[k].append((clock() - t0) / inner * 1e3)
    return {k: statistics.median(v) for k, v in times.items()}


def make_step(net, vdp: bool, batch: int, backward: bool):
    """One forward (eval, no_grad) or forward + backward of the actor loss."""
    gen = torch.Generator().manual_seed(0)
    x = torch.rand(batch, 1, 32, 32, generator=gen) * 5.0
    a = torch.randint(0, 3, (batch,), generator=gen)
    target = F.one_hot(a, 3).to(x.dtype)
    # batch 1 cannot train batch-norm on the 1x1 maps after conv 10: eval mode there
    # (the FGSM gradient of one frame); batch 16 in train mode (an A2C update)
    train = backward and batch > 1

    def step():
        net.train(train)
        if not backward:
            with torch.no_grad():
                net(x)
            return
        net.zero_grad(set_to_none=True)
        out = net(x)
        if vdp:
            loss = 0.5 * (gaussian_nll(out, target) + 1e-3 * kl_divergence(net))
        else:
            loss = F.nll_loss(torch.log(out.mean + 1e-8), a)
        loss.backward()

    return step


def apply_variant(net, variant: str) -> None:
    """Switch an implementation detail: conv=grouped|naive|separate, elu=autograd,
    fuse=off (layer by layer, no fused conv -> ELU -> batch-norm -> pool blocks)."""
    what, _, how = variant.partition("=")
    if what == "fuse":
        net.fuse = how != "off"
    for m in net.modules():
        if what == "conv" and isinstance(m, VDPConv2d):
            m._impl = how
        elif what == "elu" and isinstance(m, VDPELU):
            m.fast_path = how != "autograd"


def run_benchmarks(quick: bool, variants: list[str], clock: str = "wall") -> dict:
    repeats, inner = (7, 5) if quick else (21, 10)
    torch.manual_seed(0)
    res: dict = {"threads": torch.get_num_threads(), "torch": torch.__version__, "clock": clock}
    timer = time.process_time if clock == "cpu" else time.perf_counter
    nets = {"vdp": thesis_code_actor(), "det": thesis_code_actor(deterministic=True)}
    for variant in variants:
        nets[f"vdp[{variant}]"] = thesis_code_actor()
        apply_variant(nets[f"vdp[{variant}]"], variant)
    ex = torch.rand(1, 1, 32, 32, generator=torch.Generator().manual_seed(1)) * 5
    frozen = {name: freeze(nets[name], ex) for name in ("vdp", "det")}
    for batch in (1, 16):
        for backward in (False, True):
            key = f"{'fwdbwd' if backward else 'fwd'}_b{batch}"
            steps = {
                f"{name}_{key}_ms": make_step(net, name != "det", batch, backward)
                for name, net in nets.items()
            }
            res.update(
                {k: round(v, 3) for k, v in _medians_ms(steps, repeats, inner, timer).items()}
            )
            res[f"ratio_{key}"] = round(res[f"vdp_{key}_ms"] / res[f"det_{key}_ms"], 2)
        x = torch.rand(batch, 1, 32, 32, generator=torch.Generator().manual_seed(0)) * 5
        steps = {f"{name}_frozen_fwd_b{batch}_ms": _frozen_step(m, x) for name, m in frozen.items()}
        res.update({k: round(v, 3) for k, v in _medians_ms(steps, repeats, inner, timer).items()})
        res[f"ratio_frozen_fwd_b{batch}"] = round(
            res[f"vdp_frozen_fwd_b{batch}_ms"] / res[f"det_frozen_fwd_b{batch}_ms"], 2
        )
    return res


def _frozen_step(module, x):
    def step():
        with torch.no_grad():
            module(x)

    return step


# -- Monte Carlo error table (docs/vdp.md) ------------------------------------------------
def _rel_var_err(v_vdp: torch.Tensor, v_mc: torch.Tensor, v_in: torch.Tensor) -> float:
    """Median of |v_vdp - v_mc| / v_mc over entries with v_mc > 1e-6 v_in."""
    keep = v_mc > 1e-6 * v_in
    return ((v_vdp - v_mc).abs()[keep] / v_mc[keep]).median().item()


def _mc_elementwise(layer, fn, var: float, n: int, gen: torch.Generator) -> tuple[float, float]:
    """Max |mean error| / input sd over a grid of means; median relative variance error."""
    mu = torch.linspace(-2.0, 2.0, 21, dtype=torch.float64)
    v = torch.full_like(mu, var)
    out = layer(Gaussian(mu, var=v))
    x = mu + v.sqrt() * torch.randn(n, mu.numel(), generator=gen, dtype=torch.float64)
    y = fn(x)
    em = ((out.mean - y.mean(0)).abs() / v.sqrt()).max().item()
    return em, _rel_var_err(out.var, y.var(0), v)


def _mc_softmax(var: float, n: int, gen: torch.Generator) -> tuple[float, float]:
    """64 random (mu, Sigma ~ var): median over cases of max |mean error| / input sd and of
    the relative Frobenius error of the covariance."""
    mu = torch.randn(64, 3, generator=gen, dtype=torch.float64)
    a = torch.randn(64, 3, 3, generator=gen, dtype=torch.float64)
    cov = var * (a @ a.transpose(-1, -2) / 3 + 0.1 * torch.eye(3, dtype=torch.float64))
    out = VDPSoftmax()(Gaussian(mu, cov=cov))
    eps = torch.randn(n, 64, 3, 1, generator=gen, dtype=mu.dtype)
    p = torch.softmax(mu + (torch.linalg.cholesky(cov) @ eps)[..., 0], -1)
    m_mc = p.mean(0)
    d = p - m_mc
    c_mc = torch.einsum("nbi,nbj->bij", d, d) / (n - 1)
    sd_in = cov.diagonal(dim1=-2, dim2=-1).amax(-1).sqrt()
    em = (out.mean - m_mc).abs().amax(-1) / sd_in
    ec = (out.cov - c_mc).flatten(1).norm(dim=-1) / c_mc.flatten(1).norm(dim=-1)
    return em.median().item(), ec.median().item()


def _mc_maxpool(var: float, n: int, gen: torch.Generator) -> tuple[float, float]:
    """2x2 windows with random means: median |mean error| / input sd, median rel var error."""
    mu = torch.randn(64, 1, 2, 2, generator=gen, dtype=torch.float64)
    v = torch.full_like(mu, var)
    out = VDPMaxPool2d(2)(Gaussian(mu, var=v))
    x = mu + v.sqrt() * torch.randn(n, *mu.shape, generator=gen, dtype=mu.dtype)
    y = x.flatten(2).amax(-1)  # (n, 64)
    om, ov = out.mean.reshape(64), out.var.reshape(64)
    em = ((om - y.mean(0)).abs() / var**0.5).median().item()
    return em, _rel_var_err(ov, y.var(0), torch.full_like(ov, var))


def mc_table(n: int = 200_000) -> str:
    gen = torch.Generator().manual_seed(0)
    variances = (1e-4, 1e-2, 0.1, 0.5, 1.0, 4.0)
    rows = [
        ("ReLU, Taylor (eq 3.5)", VDPReLU(), torch.relu),
        ("ReLU, exact moments", VDPExactReLU(), torch.relu),
        ("ELU, Taylor", VDPELU(), F.elu),
        ("tanh, Taylor", VDPTanh(), torch.tanh),
        ("sigmoid, Taylor", VDPSigmoid(), torch.sigmoid),
    ]
    head = "| layer | metric | " + " | ".join(f"v={v:g}" for v in variances) + " |"
    lines = [head, "|" + "---|" * (len(variances) + 2)]
    for name, layer, fn in rows:
        errs = [_mc_elementwise(layer, fn, v, n, gen) for v in variances]
        lines.append(
            f"| {name} | max mean err / input sd | "
            + " | ".join(f"{e[0]:.3f}" for e in errs)
            + " |"
        )
        lines.append(
            f"| {name} | median rel var err | " + " | ".join(f"{e[1]:.3f}" for e in errs) + " |"
        )
    errs = [_mc_softmax(v, n // 4, gen) for v in variances]
    lines.append(
        "| softmax (3), Taylor | median max mean err / input sd | "
        + " | ".join(f"{e[0]:.3f}" for e in errs)
        + " |"
    )
    lines.append(
        "| softmax (3), Taylor | median rel Frobenius cov err | "
        + " | ".join(f"{e[1]:.3f}" for e in errs)
        + " |"
    )
    errs = [_mc_maxpool(v, n // 4, gen) for v in variances]
    lines.append(
        "| max-pool 2x2, argmax | median mean err / input sd | "
        + " | ".join(f"{e[0]:.3f}" for e in errs)
        + " |"
    )
    lines.append(
        "| max-pool 2x2, argmax | median rel var err | "
        + " | ".join(f"{e[1]:.3f}" for e in errs)
        + " |"
    )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke run)")
    parser.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    parser.add_argument(
        "--variants",
        default="",
        help="comma-separated implementation variants to time too, e.g. conv=grouped,elu=autograd",
    )
    parser.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: perf_counter; cpu: process_time (CPU seconds of this process, less "
        "sensitive to other processes on a busy machine; meaningful with --threads 1)",
    )
    add_allocator_option(parser)
    parser.add_argument("--mc-table", action="store_true", help="print the MC error table")
    args = parser.parse_args()
    allocator = apply_allocator_option(args.allocator)
    torch.set_num_threads(args.threads)
    if args.mc_table:
        print(mc_table(50_000 if args.quick else 200_000))
    variants = [s for s in args.variants.split(",") if s]
    res = run_benchmarks(args.quick, variants, args.clock)
    res["allocator"] = allocator
    res["quick"] = args.quick
    print(json.dumps(res))


if __name__ == "__main__":
    main()
