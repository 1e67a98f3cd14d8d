"""Benchmark the thesis-code actor, VDP vs deterministic, on CPU with 2 threads.

    python benchmarks/bench_vdp.py [--quick] [--threads 2] [--clock wall|cpu]
        [--allocator tuned|default] [--variants fuse=off,conv=grouped,elu=autograd]
        [--mc-table] [--ab-internals [--rounds 9]]
        [--sampling [--frames 128] [--reference-samples 300] [--rounds 15]]

Figures (milliseconds, medians over repeats):

* ``fwd_b{1,16}``: forward in eval mode under ``torch.no_grad`` (action selection);
* ``frozen_fwd_b{1,16}``: the same forward of the TorchScript export
  (:func:`activeslam.vdp.export.freeze`: traced, frozen), the inference path for a robot;
* ``onnx_fwd_b1``: the ONNX export of ``activeslam export``
  (:func:`activeslam.agents.onnx_export.export_onnx` of ``ActorOutputs``: mu, Sigma and the
  logits' mean and covariance) on onnxruntime's CPU provider with ``--threads`` intra-op
  threads, timed round-robin with the frozen forward at batch 1 (skipped, with a note,
  when onnxscript / onnxruntime are not installed);
* ``fwdbwd_b{1,16}``: forward + backward (train mode at batch 16, eval mode at batch 1,
  where batch-norm cannot use batch statistics of 1x1 maps) of the actor loss: VDP
  0.5 * (NLL(onehot(a), mu, Sigma) + 1e-3 KL) (thesis code); DET cross-entropy.

``--variants`` also times the VDP actor with other implementations (see
:func:`apply_variant`); ``--mc-table`` prints the Monte Carlo error table of docs/vdp.md.
``--ab-internals`` runs, instead, the same-process A/B of each private PyTorch internal the
layers used against its public equivalent (:func:`ab_internals`; one JSON line each, as
recorded in benchmarks/results/vdp.jsonl).
``--allocator tuned`` (default) runs under :func:`activeslam.allocator.tune_allocator`, as
the CLI does (training, evaluation and its workers); ``default`` keeps glibc's settings (a
library user's script that does not call it).
``--sampling`` runs, instead, the cost of VDP's variance against sampling
(:func:`sampling_benchmark`), on the trained zoo actors ``zoo/bayes/seed0`` and its DET
twin ``zoo/det/seed0`` and ``--frames`` real circuit2 frames (``collect_frames`` of
benchmarks/vdp_accuracy.py: ten robots from seeded random spawns, driven greedily by the
Bayes actor, every 4th step kept). References per frame, with a_hat = argmax of the
reference mean: Var[p_a_hat] and tr Var[p] of a Monte Carlo over ``--reference-samples``
weight draws (``activeslam.vdp.monte_carlo``) of the Bayes actor, and of as many MC-dropout
masks of the DET actor (``MCDropoutPolicy``'s computation); softmax in float64 throughout.
Estimators: ``det`` (the DET forward, the time baseline, no variance), ``vdp`` (one VDP
forward), ``mc10``/``mc30`` (weight MC with T draws) against the weight reference; ``mcdropout10``/``mcdropout30`` (MC dropout with T
masks on the DET actor: a different network's uncertainty) against the dropout reference.
Each gets ms at batch 1 and 16 (medians over ``--rounds`` interleaved rounds), the ratio to
``det`` at batch 16, the median over frames of |v - v_ref| / v_ref of Var[p_a_hat] (and of
tr Var[p]) and the Spearman correlation over frames of Var[p_a_hat]; an MC estimator's
errors are the mean over up to 10 disjoint T-draw blocks of a second, independent pool.
``mc_error_by_T``: the weight-MC error at T in ``ERROR_GRID``, from which the headline
(printed before the JSON line) takes the T that matches VDP's error.
The last line printed is one JSON object with all figures (with ``--ab-internals``: one
line per comparison).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import math
import statistics
import time
from pathlib import Path

import torch
import torch.nn.functional as F

from activeslam.allocator import add_allocator_option, apply_allocator_option
from activeslam.seeding import derive_seed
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


def make_step(net, vdp: bool, batch: int, backward: bool, kl=kl_divergence):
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
            loss = 0.5 * (gaussian_nll(out, target) + 1e-3 * kl(net))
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
        if batch == 1:
            steps.update(_onnx_steps(nets, x, res))
        res.update({k: round(v, 3) for k, v in _medians_ms(steps, repeats, inner, timer).items()})
        res[f"ratio_frozen_fwd_b{batch}"] = round(
            res[f"vdp_frozen_fwd_b{batch}_ms"] / res[f"det_frozen_fwd_b{batch}_ms"], 2
        )
    if "vdp_onnx_fwd_b1_ms" in res:
        res["ratio_onnx_fwd_b1"] = round(res["vdp_onnx_fwd_b1_ms"] / res["det_onnx_fwd_b1_ms"], 2)
    return res


def _onnx_steps(nets: dict, x: torch.Tensor, res: dict) -> dict:
    """``{vdp,det}_onnx_fwd_b1_ms`` steps: each actor exported as ``activeslam export``
    does, run by onnxruntime on ``x`` with torch's thread count (empty if not installed)."""
    import tempfile
    from pathlib import Path

    try:
        import onnxruntime as ort

        from activeslam.agents.onnx_export import ActorOutputs, export_onnx
        from activeslam.runtime import INPUT_NAME, OUTPUTS
        from activeslam.vdp.export import _inference_copy
    except ImportError as exc:
        res["onnx"] = f"skipped: {exc.name} is not installed"
        return {}
    res["onnxruntime"] = ort.__version__
    opts = ort.SessionOptions()
    opts.intra_op_num_threads, opts.inter_op_num_threads = torch.get_num_threads(), 1
    feed = {INPUT_NAME: x.numpy()}
    steps = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, kind in (("vdp", "bayes"), ("det", "det")):
            path = Path(tmp) / f"{name}.onnx"
            export_onnx(ActorOutputs(_inference_copy(nets[name])), (x.repeat(2, 1, 1, 1),),
                        path, input_names=[INPUT_NAME], output_names=OUTPUTS[kind])  # fmt: skip
            session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
            steps[f"{name}_onnx_fwd_b1_ms"] = lambda s=session: s.run(None, feed)
    return steps


def _frozen_step(module, x):
    def step():
        with torch.no_grad():
            module(x)

    return step


# -- A/B of private PyTorch internals against their public equivalents -------------------
def _ab_medians(steps: dict, rounds: int, inner: int, clock) -> dict:
    """Median over ``rounds`` of the ms per call of each step; within a round the steps run
    one after the other, in reversed order every other round (interleaved, one process)."""
    for fn in steps.values():
        for _ in range(3):
            fn()
    times: dict = {k: [] for k in steps}
    keys = list(steps)
    for r in range(rounds):
        for k in keys if r % 2 == 0 else keys[::-1]:
            t0 = clock()
            for _ in range(inner):
                steps[k]()
            times[k].append((clock() - t0) / inner * 1e3)
    return {k: round(statistics.median(v), 4) for k, v in times.items()}


def _unit_kl_function(net, foreach: bool = True) -> torch.Tensor:
    """The summed "unit" KL as the removed ``posterior._UnitKL`` computed it: one autograd
    Function, the weights entering through one squared norm per layer (``torch._foreach_norm``,
    private) and their gradients by ``torch._foreach_mul`` (private); ``foreach=False``: the
    same Function with ``torch.linalg.vector_norm`` and one multiply per weight (public).
    Same value and gradients as ``kl_divergence``."""
    import math

    from activeslam.vdp import VariationalLayer

    class UnitKL(torch.autograd.Function):
        @staticmethod
        def forward(ctx, sp2, dims, *tensors):
            n = len(dims)
            weights, rhos = tensors[:n], tensors[n:]
            sizes = [r.shape[0] for r in rhos]
            s = F.softplus(torch.cat(rhos))
            h = s / sp2 - torch.log(s)
            t = torch.stack([part.sum() for part in h.split(sizes)])
            if foreach:
                q = torch.stack(torch._foreach_norm(weights)).square()
            else:
                q = torch.stack([torch.linalg.vector_norm(w) for w in weights]).square()
            d = t.new_tensor(dims)
            const = t.new_tensor([nl * dl for nl, dl in zip(sizes, dims, strict=True)])
            ctx.sp2, ctx.dims, ctx.sizes = sp2, dims, sizes
            ctx.save_for_backward(*tensors)
            return (0.5 * (d * t + const * (math.log(sp2) - 1.0) + q / sp2)).sum()

        @staticmethod
        def backward(ctx, g):
            n = len(ctx.dims)
            weights, rhos = ctx.saved_tensors[:n], ctx.saved_tensors[n:]
            rho = torch.cat(rhos)
            dh = (1.0 / ctx.sp2 - 1.0 / F.softplus(rho)) * torch.sigmoid(rho) * (0.5 * g)
            c = g / ctx.sp2
            dw = torch._foreach_mul(weights, c) if foreach else [w * c for w in weights]
            drho = [part * dl for part, dl in zip(dh.split(ctx.sizes), ctx.dims, strict=True)]
            return (None, None, *dw, *drho)

    layers = [m for m in net.modules() if isinstance(m, VariationalLayer)]
    dims = tuple(float(m.weight.shape[1:].numel()) for m in layers)
    tensors = (*(m.weight for m in layers), *(m.rho for m in layers))
    return UnitKL.apply(layers[0].prior_var, dims, *tensors)


def _conv_act_bn_pool_tap():
    """The removed fused-block backward (private ``torch.ops.aten.elu_backward``,
    ``threshold_backward`` and ``torch._C._current_graph_task_id``): the variance path's
    gradient at the pooled positions is scatter-added in place into the ELU backward of the
    mean path instead of autograd's gather backward. Returns a drop-in for
    ``fused.conv_act_bn_pool``."""
    from torch.autograd.function import once_differentiable

    from activeslam.vdp import as_gaussian, fused

    class Tap:
        def __init__(self):
            self.flat = self.grad = None
            self.task = -1

    class Elu1Mean(torch.autograd.Function):
        @staticmethod
        def forward(ctx, mu, tap):
            ctx.save_for_backward(mu)
            ctx.tap = tap
            return F.elu(mu)

        @staticmethod
        @once_differentiable
        def backward(ctx, dy):
            (mu,) = ctx.saved_tensors
            dmu = torch.ops.aten.elu_backward(dy, 1.0, 1.0, 1.0, False, mu)
            tap = ctx.tap
            if tap.grad is not None and tap.task == torch._C._current_graph_task_id():
                dmu.view(*dmu.shape[:2], -1).scatter_add_(2, tap.flat, tap.grad)
            tap.grad = None
            return dmu, None

    class Elu1PooledVar(torch.autograd.Function):
        @staticmethod
        def forward(ctx, y, vp, flat, tap):
            ctx.set_materialize_grads(False)
            yp = y.reshape(*flat.shape[:2], -1).gather(2, flat).reshape(vp.shape)
            g = (yp + 1.0).clamp(max=1.0)
            g2 = g * g
            ctx.save_for_backward(vp, yp, g2)
            ctx.tap = tap
            tap.flat = flat
            return vp * g2

        @staticmethod
        @once_differentiable
        def backward(ctx, dout):
            if dout is None:
                return None, None, None, None
            vp, yp, g2 = ctx.saved_tensors
            dv = dout * g2
            if ctx.needs_input_grad[0]:
                curv = torch.ops.aten.threshold_backward(dv * vp * 2.0, -yp, 0.0)
                ctx.tap.grad = curv.reshape(ctx.tap.flat.shape)
                ctx.tap.task = torch._C._current_graph_task_id()
            return None, dv if ctx.needs_input_grad[1] else None, None, None

    def conv_act_bn_pool(conv, act, bn, pool, x):
        x = as_gaussian(x)
        if x.is_deterministic and conv.variance == "unit":
            mu = conv._conv(x.mean, conv.weight, conv.bias)
            patch, vconv = conv._patchsum(x.mean * x.mean), None
        else:
            out = conv._forward_diag(x)
            mu, vconv = out.mean, out.var
        elu1 = fused._elu1(act)
        tap = Tap() if elu1 and torch.is_grad_enabled() and mu.requires_grad else None
        y = act._value(mu) if tap is None else Elu1Mean.apply(mu, tap)
        fused._run_pre_hooks(bn, y)
        a2 = 1.0 / bn._denominator(y)
        if bn.weight is not None:
            a2 = a2 * bn.weight * bn.weight
        mean, idx = pool._pool(torch.nn.BatchNorm2d.forward(bn, y), True)
        flat = idx.reshape(*mean.shape[:2], -1)
        if vconv is None:
            var = fused._gather(patch, flat, mean.shape) * conv.weight_var().view(1, -1, 1, 1)
            bv = conv._bias_var()
            if bv is not None:
                var = var + bv.view(1, -1, 1, 1)
        else:
            var = fused._gather(vconv, flat, mean.shape)
        if tap is not None:
            var = Elu1PooledVar.apply(y, var, flat, tap)
        elif elu1:
            var = fused._elu1_pooled_var(y, var, flat)
        else:
            var = var * act._value_and_grad(fused._gather(mu, flat, mean.shape))[1] ** 2
        return Gaussian(mean, var=var * a2.view(1, -1, 1, 1))

    return conv_act_bn_pool


def ab_internals(rounds: int = 9, clock: str = "cpu") -> list[dict]:
    """Each private internal against its public equivalent, in this one process: the
    relevant op and the thesis actor's forward + backward at batch 16 (train mode), each
    variant timed ``rounds`` times interleaved with the others; medians (ms)."""
    from activeslam.vdp import VDPSequential, activations, container
    from activeslam.vdp import _torch_compat as compat

    timer = time.process_time if clock == "cpu" else time.perf_counter
    torch.manual_seed(0)
    net = thesis_code_actor()
    step = make_step(net, True, 16, True)
    gen = torch.Generator().manual_seed(0)
    lines = []

    def record(what, private, public, op, op_ms, step_ms):
        """One JSON line. private_gain: (fastest public variant / private) - 1;
        time_vs_first: each variant's time over the first one's (the library's choice)."""
        gain, rel = {}, {}
        for key, ms in (("op", op_ms), ("step", step_ms)):
            if ms:
                fastest = min(t for k, t in ms.items() if k != private)
                gain[key] = round(fastest / ms[private] - 1.0, 3)
                first = next(iter(ms.values()))
                rel[key] = {k: round(t / first, 3) for k, t in ms.items()}
        lines.append({
            "comparison": what, "private": private, "public": public, "op": op,
            "op_ms": op_ms, "step_ms": step_ms, "private_gain": gain,
            "pays_5pct_on": [k for k, g in gain.items() if g >= 0.05], "time_vs_first": rel,
            "rounds": rounds, "clock": clock, "threads": torch.get_num_threads(),
        })  # fmt: skip

    def same(a, b, what):  # the variants compute the same function
        for x, y in zip(a, b, strict=True):
            torch.testing.assert_close(x, y, rtol=1e-4, atol=1e-6, msg=what)

    # 1. KL: the removed _UnitKL (foreach ops) against the per-layer sum of kl()
    def kl_op(fn):
        def run():
            net.zero_grad(set_to_none=True)
            fn(net).backward()

        return run

    kls = {
        "per_layer_sum": kl_divergence,
        "unit_kl_foreach": _unit_kl_function,
        "unit_kl_public": lambda m: _unit_kl_function(m, foreach=False),
    }
    grads = []
    for fn in kls.values():
        kl_op(fn)()
        grads.append([p.grad.clone() for p in net.parameters() if p.grad is not None])
    for g in grads[1:]:
        same(grads[0], g, "KL gradients")
    op = _ab_medians({k: kl_op(f) for k, f in kls.items()}, rounds, 20, timer)
    st = _ab_medians(
        {k: make_step(net, True, 16, True, kl=f) for k, f in kls.items()}, rounds, 5, timer
    )
    record("kl_divergence", "unit_kl_foreach", "per_layer_sum, unit_kl_public",
           "KL forward + backward, thesis actor", op, st)  # fmt: skip

    # 2. the ELU Taylor backward's indicator 1[mu < 0]
    ind = {
        "threshold_backward": compat.threshold_backward,
        "mul_mask": lambda g, x, t: g * (x > t),
        "where": lambda g, x, t: torch.where(x <= t, 0.0, g),
    }
    real = activations.threshold_backward
    mu = torch.randn(16, 32, 16, 16, generator=gen).requires_grad_()
    v = (torch.rand(16, 32, 16, 16, generator=gen) * 1e-3).requires_grad_()
    elu = VDPELU()

    def with_ind(name, fn):
        def run():
            activations.threshold_backward = ind[name]
            fn()

        return run

    def elu_op():
        mu.grad = v.grad = None
        out = elu(Gaussian(mu, var=v))
        torch.autograd.backward([out.mean, out.var], [torch.ones_like(mu), torch.ones_like(v)])

    try:
        grads = []
        for k in ind:
            with_ind(k, elu_op)()
            grads.append([mu.grad.clone(), v.grad.clone()])
        same(grads[0], grads[1], "ELU gradients")
        same(grads[0], grads[2], "ELU gradients")
        op = _ab_medians({k: with_ind(k, elu_op) for k in ind}, rounds, 20, timer)
        st = _ab_medians({k: with_ind(k, step) for k in ind}, rounds, 5, timer)
    finally:
        activations.threshold_backward = real
    record("elu_taylor_indicator", "threshold_backward", "mul_mask, where",
           "VDPELU forward + backward, (16, 32, 16, 16)", op, st)  # fmt: skip

    # 3. the fused block's ELU backward: removed tap Functions against autograd
    blocks = {"autograd": container.conv_act_bn_pool, "tap": _conv_act_bn_pool_tap()}
    block = VDPSequential(*list(net)[:4])  # conv 1 -> ELU -> batch-norm -> pool (shared)
    x = torch.rand(16, 1, 32, 32, generator=gen) * 5.0

    def with_block(name, fn):
        def run():
            container.conv_act_bn_pool = blocks[name]
            fn()

        return run

    def block_op():
        block.train()
        block.zero_grad(set_to_none=True)
        out = block(x)
        (out.mean.sum() + out.var.sum()).backward()

    try:
        grads = []
        for k in blocks:  # one pass each from the same state (batch-norm updates its buffers)
            b = copy.deepcopy(block).train()
            container.conv_act_bn_pool = blocks[k]
            out = b(x)
            (out.mean.sum() + out.var.sum()).backward()
            grads.append([p.grad for p in b.parameters()])
        same(*grads, "fused block gradients")
        op = _ab_medians({k: with_block(k, block_op) for k in blocks}, rounds, 10, timer)
        st = _ab_medians({k: with_block(k, step) for k in blocks}, rounds, 5, timer)
    finally:
        container.conv_act_bn_pool = blocks["autograd"]
    record("fused_elu_backward", "tap", "autograd",
           "fused conv 1 block forward + backward, batch 16, train", op, st)  # fmt: skip

    # 4. the hook dictionaries: what they buy is the fusion itself (no public hook query)
    def with_fuse(on):
        def run():
            net.fuse = on
            step()

        return run

    st = _ab_medians({"fused": with_fuse(True), "fuse_off": with_fuse(False)}, rounds, 5, timer)
    net.fuse = True
    record("hook_dicts", "fused", "fuse_off", None, None, st)
    return lines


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


# -- cost against sampling (--sampling): VDP, weight MC and MC dropout, trained actors ----
BAYES_CHECKPOINT = "src/activeslam/models/zoo/bayes/seed0"
DET_CHECKPOINT = "src/activeslam/models/zoo/det/seed0"
ERROR_GRID = (2, 3, 5, 10, 30, 100)
"""Sample counts T whose weight-MC variance error is measured to find the T matching VDP's."""
MAX_BLOCKS = 10
"""An MC estimator's error: the mean over up to this many disjoint T-draw blocks."""
DROPOUT_CHUNK = 10
"""Masks per pass when drawing the MC-dropout reference and pool (memory)."""


def _accuracy_module():
    """benchmarks/vdp_accuracy.py (for its frame collector), loaded by path."""
    path = Path(__file__).with_name("vdp_accuracy.py")
    spec = importlib.util.spec_from_file_location("vdp_accuracy", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _vdp_var(actor, x: torch.Tensor) -> torch.Tensor:
    """(B, A) diagonal of VDP's Sigma, the softmax applied in float64 to the logits'
    Gaussian (as benchmarks/vdp_accuracy.py: the first-order rule, not float32's floor)."""
    with torch.no_grad():
        logits = actor.net[:-1](x)
        probs = actor.net[-1](Gaussian(logits.mean.double(), cov=logits.cov.double()))
    return probs.cov.diagonal(dim1=-2, dim2=-1)


def _weight_draws(actor, x: torch.Tensor, n: int, gen: torch.Generator) -> torch.Tensor:
    """(n, B, A) float64 action probabilities, one weight-posterior draw each."""
    from activeslam.vdp.monte_carlo import monte_carlo

    with torch.no_grad():
        return torch.softmax(monte_carlo(actor.net[:-1], x, n, gen).double(), -1)


def _dropout_draws(actor, x: torch.Tensor, n: int, gen: torch.Generator, chunk: int = 0):
    """(n, B, A) float64 probabilities of ``n`` MC-dropout masks from
    :meth:`MCDropoutPolicy.sample_probs` itself (dropout on, the rest in eval mode, the
    layers before the first dropout once, the softmax in float64 on the logits), masks
    drawn from ``gen``; ``chunk`` masks per pass (0: all in one)."""
    from activeslam.agents import MCDropoutPolicy

    parts, left, chunk = [], n, chunk or n
    while left > 0:
        k = min(left, chunk)
        policy = MCDropoutPolicy(actor, samples=max(k, 2))
        policy.generator = gen
        parts.append(policy.sample_probs(x)[:k])
        left -= k
    return torch.cat(parts)


def _reference(draws: torch.Tensor) -> dict:
    """a_hat = argmax of the draws' mean, Var[p_a_hat] and tr Var[p] per frame."""
    var = draws.var(0)
    a = draws.mean(0).argmax(-1)
    return {"a": a, "var": var[torch.arange(len(a)), a], "trace": var.sum(-1)}


def _errors(var: torch.Tensor, ref: dict) -> dict:
    """Median |v - v_ref| / v_ref over frames (v_ref > 0) of Var[p_a_hat] and tr Var[p];
    Spearman rank correlation over frames of Var[p_a_hat]."""
    from scipy.stats import spearmanr

    v = var[torch.arange(len(ref["a"])), ref["a"]]
    out = {}
    for key, est, r in (("var", v, ref["var"]), ("trace", var.sum(-1), ref["trace"])):
        keep = r > 0
        out[f"{key}_rel_err_median"] = ((est - r).abs()[keep] / r[keep]).median().item()
    constant = bool((v == v[0]).all() or (ref["var"] == ref["var"][0]).all())
    rho = math.nan if constant else float(spearmanr(v.numpy(), ref["var"].numpy()).statistic)
    out["spearman"] = rho if math.isfinite(rho) else None
    return out


def _block_errors(pool: torch.Tensor, t: int, ref: dict) -> dict:
    """Errors of T = ``t`` draw estimates, averaged over disjoint blocks of ``pool``."""
    n = min(len(pool) // t, MAX_BLOCKS)
    blocks = [_errors(pool[i * t : (i + 1) * t].var(0), ref) for i in range(n)]
    out: dict = {"repeats": len(blocks)}
    for k in blocks[0]:
        vals = [b[k] for b in blocks if b[k] is not None]
        out[k] = statistics.fmean(vals) if vals else None
    return out


def _sampling_errors(bayes, det, x, reference: int, ts, grid, seed: int) -> dict:
    """Each estimator's errors against its reference (weight MC for VDP and mcT; MC
    dropout of ``reference`` masks for mcdropoutT) and the weight-MC error at each T of
    ``grid``; the MC pools are independent of the references."""
    gens = [torch.Generator().manual_seed(derive_seed(seed, k)) for k in (1, 2, 3, 4)]
    ref_w = _reference(_weight_draws(bayes, x, reference, gens[0]))
    pool_w = _weight_draws(bayes, x, max(reference, *ts), gens[1])
    ref_d = _reference(_dropout_draws(det, x, reference, gens[2], DROPOUT_CHUNK))
    pool_d = _dropout_draws(det, x, max(reference, *ts), gens[3], DROPOUT_CHUNK)
    out = {"vdp": _errors(_vdp_var(bayes, x), ref_w)}
    for t in ts:
        out[f"mc{t}"] = _block_errors(pool_w, t, ref_w)
        out[f"mcdropout{t}"] = _block_errors(pool_d, t, ref_d)
    by_t = {str(t): _block_errors(pool_w, t, ref_w) for t in grid if t <= len(pool_w)}
    refs = {
        name: {"var_median": r["var"].median().item(), "trace_median": r["trace"].median().item()}
        for name, r in (("weight_mc", ref_w), ("dropout_mc", ref_d))
    }
    return {"estimators": out, "mc_error_by_T": by_t, "reference": refs}


def _calibrated_medians(steps: dict, rounds: int, clock, target_ms: float = 20.0) -> dict:
    """Median ms per call of each step over ``rounds`` interleaved rounds (order reversed
    every other round); each step repeated within a round to last about ``target_ms``."""
    inner = {}
    for k, fn in steps.items():
        fn()
        t0 = clock()
        fn()
        inner[k] = max(1, math.ceil(target_ms / max((clock() - t0) * 1e3, 1e-3)))
    times: dict = {k: [] for k in steps}
    keys = list(steps)
    for r in range(rounds):
        for k in keys if r % 2 == 0 else keys[::-1]:
            t0 = clock()
            for _ in range(inner[k]):
                steps[k]()
            times[k].append((clock() - t0) / inner[k] * 1e3)
    return {k: statistics.median(v) for k, v in times.items()}


def _sampling_steps(bayes, det, x: torch.Tensor, ts) -> dict:
    """``{(estimator, batch): step}``: each estimator's per-frame variances on ``x``."""
    gen = torch.Generator().manual_seed(0)

    def weight_mc(xb, t):
        return lambda: _weight_draws(bayes, xb, t, gen).var(0)

    def dropout_mc(xb, t):
        return lambda: _dropout_draws(det, xb, t, gen).var(0)

    steps: dict = {}
    for batch in (1, 16):
        xb = x[:batch].repeat(-(-batch // len(x)), 1, 1, 1)[:batch]
        steps["det", batch] = _frozen_step(det, xb)
        steps["vdp", batch] = lambda xb=xb: _vdp_var(bayes, xb)
        for t in ts:
            steps[f"mc{t}", batch] = weight_mc(xb, t)
            steps[f"mcdropout{t}", batch] = dropout_mc(xb, t)
    return steps


def _matching_t(by_t: dict, err: float) -> tuple[float, str]:
    """The T at which the weight-MC error reaches ``err``: log-log interpolation between
    the measured T (error ~ T^-1/2 beyond the last), and a note on how it was found."""
    pts = sorted((int(t), e["var_rel_err_median"]) for t, e in by_t.items())
    if err >= pts[0][1]:
        return float(pts[0][0]), f"VDP's error is above even T = {pts[0][0]}'s ({pts[0][1]:.3g})"
    for (t0, e0), (t1, e1) in zip(pts, pts[1:], strict=False):
        if e1 <= err <= e0:
            f = math.log(e0 / err) / math.log(e0 / e1) if e0 > e1 else 1.0
            return t0 * (t1 / t0) ** f, f"log-log interpolation between T = {t0} and {t1}"
    t_last, e_last = pts[-1]
    return t_last * (e_last / err) ** 2, f"extrapolated beyond T = {t_last} as error ~ T^-1/2"


def _headline(res: dict, ts) -> str:
    """The sentence printed before the JSON line (ratios at batch 16)."""
    vdp = res["vdp"]
    z, how = _matching_t(res["mc_error_by_T"], vdp["var_rel_err_median"])
    zi = max(2, round(z))
    if f"mc{zi}" in res:
        ms, cost = res[f"mc{zi}"]["ms_b16"], "measured"
    else:  # linear in T through the two timed MC estimators
        (ta, ma), (tb, mb) = [(t, res[f"mc{t}"]["ms_b16"]) for t in (min(ts), max(ts))]
        ms, cost = ma + (mb - ma) * (zi - ta) / max(tb - ta, 1), "cost linear in T from mc timings"
    w = ms / res["det"]["ms_b16"]
    text = (
        f"VDP costs {vdp['ratio_to_det_b16']:.2f}x a deterministic forward for a median "
        f"variance error of {vdp['var_rel_err_median']:.3f}; weight sampling needs "
        f"T = {zi} ({w:.1f}x the cost) for the same error ({how}; {cost}; batch 16)"
    )
    e10 = res["mc_error_by_T"].get("10", {}).get("var_rel_err_median")
    if e10 is not None and vdp["var_rel_err_median"] > e10:
        text += f". VDP's error is worse than even mc10's ({e10:.3f})"
    t_min = min(res["mc_error_by_T"], key=int)
    s_min = res["mc_error_by_T"][t_min]["spearman"]
    if None not in (vdp["spearman"], s_min) and vdp["spearman"] < s_min:
        text += (f"; its Spearman rank correlation ({vdp['spearman']:.2f}) is below even "
                 f"T = {t_min}'s ({s_min:.2f})")  # fmt: skip
    return text + "."


def _estimator_row(name: str, ms: dict, errors: dict) -> dict:
    e = errors.get(name, {})
    against = "dropout_mc" if name.startswith("mcdropout") else "weight_mc"
    return {
        "ms_b1": round(ms[name, 1], 3),
        "ms_b16": round(ms[name, 16], 3),
        "ratio_to_det_b16": round(ms[name, 16] / ms["det", 16], 2),
        "var_rel_err_median": e.get("var_rel_err_median"),
        "trace_rel_err_median": e.get("trace_rel_err_median"),
        "spearman": e.get("spearman"),
        "repeats": e.get("repeats"),
        "against": None if name == "det" else against,
    }


def sampling_benchmark(
    frames=128, reference=300, ts=(10, 30), grid=ERROR_GRID, rounds=15, seed=0, clock="wall"
) -> dict:
    """Cost against sampling (module docstring, ``--sampling``): one dict, with headline."""
    from activeslam.agents.trainer import load_actor

    t_start = time.perf_counter()
    root = Path(__file__).resolve().parents[1]
    bayes, det = load_actor(root / BAYES_CHECKPOINT), load_actor(root / DET_CHECKPOINT)
    x = _accuracy_module().collect_frames(bayes, frames, seed)
    errs = _sampling_errors(bayes, det, x, reference, ts, grid, seed)
    timer = time.process_time if clock == "cpu" else time.perf_counter
    ms = _calibrated_medians(_sampling_steps(bayes, det, x, ts), rounds, timer)
    res: dict = {
        "benchmark": "bench_vdp_sampling",
        "bayes_net": BAYES_CHECKPOINT,
        "det_net": DET_CHECKPOINT,
        "frames": len(x),
        "reference_samples": reference,
        "seed": seed,
        "rounds": rounds,
        "clock": clock,
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
    }
    for name in ["det", "vdp", *(f"{k}{t}" for t in ts for k in ("mc", "mcdropout"))]:
        res[name] = _estimator_row(name, ms, errs["estimators"])
    res["mc_error_by_T"], res["reference"] = errs["mc_error_by_T"], errs["reference"]
    res["headline"] = _headline(res, ts)
    res["seconds"] = round(time.perf_counter() - t_start, 1)
    return _round_floats(res)


def _round_floats(d):
    if isinstance(d, dict):
        return {k: _round_floats(v) for k, v in d.items()}
    return float(f"{d:.4g}") if isinstance(d, float) else d


def _main_sampling(args, allocator: str) -> None:
    """``--sampling``: a Markdown table, the headline, then the JSON line."""
    if args.frames < 3 or args.reference_samples < 30:
        raise SystemExit("--sampling needs --frames >= 3 and --reference-samples >= 30")
    rounds = 15 if args.rounds is None else args.rounds
    res = sampling_benchmark(args.frames, args.reference_samples, rounds=rounds, clock=args.clock)
    print(sampling_table(res))
    print(res["headline"])
    print(json.dumps({**res, "allocator": allocator}))


def sampling_table(res: dict) -> str:
    """The estimators as a Markdown table (docs/vdp.md)."""
    keys = ("ms_b1", "ms_b16", "ratio_to_det_b16", "var_rel_err_median",
            "trace_rel_err_median", "spearman", "against")  # fmt: skip
    lines = [
        "| estimator | ms b1 | ms b16 | / det (b16) | median rel err Var[p_a_hat] | "
        "median rel err tr Var[p] | Spearman | against |",
        "|" + "---|" * 8,
    ]
    for name, e in res.items():
        if isinstance(e, dict) and "ms_b16" in e:
            cells = ["-" if e[k] is None else f"{e[k]:.3g}" if isinstance(e[k], float)
                     else str(e[k]) for k in keys]  # fmt: skip
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _add_sampling_options(parser: argparse.ArgumentParser) -> None:
    """``--rounds`` (shared with ``--ab-internals``) and the ``--sampling`` options."""
    parser.add_argument(
        "--rounds",
        type=int,
        default=None,
        help="--ab-internals rounds (>= 5, default 9); --sampling (default 15)",
    )
    parser.add_argument(
        "--sampling",
        action="store_true",
        help="cost of VDP's variance against MC sampling, trained actors",
    )
    parser.add_argument("--frames", type=int, default=128, help="--sampling frames")
    parser.add_argument(
        "--reference-samples",
        type=int,
        default=300,
        help="--sampling: draws of the MC references (and of the MC pools)",
    )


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
    parser.add_argument(
        "--ab-internals",
        action="store_true",
        help="A/B each private PyTorch internal against its public equivalent instead "
        "(one JSON line each; --clock cpu recommended, with --threads 1)",
    )
    _add_sampling_options(parser)
    args = parser.parse_args()
    allocator = apply_allocator_option(args.allocator)
    torch.set_num_threads(args.threads)
    if args.sampling:
        return _main_sampling(args, allocator)
    if args.ab_internals:
        args.rounds = 9 if args.rounds is None else args.rounds
        if args.rounds < 5:
            parser.error("--rounds must be >= 5")
        for line in ab_internals(args.rounds, args.clock):
            print(json.dumps({**line, "allocator": allocator, "torch": torch.__version__}))
        return
    if args.mc_table:
        print(mc_table(50_000 if args.quick else 200_000))
    variants = [s for s in args.variants.split(",") if s]
    res = run_benchmarks(args.quick, variants, args.clock)
    res["allocator"] = allocator
    res["quick"] = args.quick
    print(json.dumps(res))


if __name__ == "__main__":
    main()
