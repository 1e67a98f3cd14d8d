"""benchmarks/vdp_accuracy.py: a --quick run on the shipped actor prints its tables and a
JSON line of finite figures."""

from __future__ import annotations

import json
import math

import pytest
import torch

CHECKPOINT = "src/activeslam/models/bayes"


def _assert_finite(tree, where=""):
    if isinstance(tree, dict):
        for k, v in tree.items():
            _assert_finite(v, f"{where}/{k}")
    else:
        assert isinstance(tree, float | int) and math.isfinite(tree), (where, tree)


def test_quick_run_prints_tables_and_finite_json(benchmark_script, capsys):
    script = benchmark_script("vdp_accuracy")
    res = script.main(["--quick", "--checkpoints", CHECKPOINT, "--seed", "0", "--layers"])
    out = capsys.readouterr().out.strip().splitlines()
    line = json.loads(out[-1])
    assert line == res
    assert any(r.startswith("| clean | Sigma[a_hat,a_hat] |") for r in out)
    assert (line["frames"], line["samples"], line["sigmas"], line["seed"]) == (
        16,
        50,
        [0.1, 0.5],
        0,
    )
    assert line["benchmark"] == "vdp_accuracy" and line["quick"] is True
    assert line["checkpoints"] == ["bayes"]
    assert math.isfinite(line["seconds"]) and line["seconds"] > 0
    conditions = ["clean", "sigma=0.1", "sigma=0.5"]
    for tree in (line["pooled"], line["networks"]["bayes"]):
        assert list(tree) == conditions
        for cond in conditions:
            entry = tree[cond]
            assert set(entry) == {*script.QUANTITIES, "softmax_rules", "agreement", "unresolved"}
            for q in script.QUANTITIES:
                assert set(script.METRICS) <= set(entry[q])
                assert entry[q]["mc_median"] > 0 and entry[q]["mc_rel_se_median"] > 0
            assert set(entry["softmax_rules"]) == {
                f"{src}/{rule}" for src in script.LOGIT_SOURCES for rule in script.SOFTMAX_RULES
            }
            assert 0 <= entry["agreement"] <= 1 and 0 <= entry["unresolved"] <= 1
            _assert_finite(entry, cond)
    layers = line["layers"]
    assert [r["layer"] for r in layers][:2] == [0, 1]  # conv 1, ELU 1 (no dropout/flatten)
    for r in layers:
        _assert_finite({k: v for k, v in r.items() if k != "module"}, f"layer {r['layer']}")
    # conv 1 (deterministic input): the diagonal rule is exact, up to MC noise
    assert 0.8 < layers[0]["median_ratio"] < 1.25


def test_arguments_are_checked(benchmark_script):
    script = benchmark_script("vdp_accuracy")
    with pytest.raises(SystemExit):
        script.main(["--quick", "--checkpoints", CHECKPOINT, "--samples", "2"])
    with pytest.raises(SystemExit):
        script.main(["--quick", "--checkpoints", CHECKPOINT, "--sigmas", "0.1,x"])
    with pytest.raises(SystemExit):
        script.main(["--quick", "--checkpoints", CHECKPOINT, "--activations", "elu,gelu"])
    with pytest.raises(SystemExit) as twice:
        script.main(["--quick", "--checkpoints", CHECKPOINT, "--activations", "elu,elu"])
    assert twice.value.code == 2


def test_an_activation_swap_replaces_every_elu_and_refits_batch_norm(benchmark_script, frames):
    """``exact-relu``: every ELU of a copy becomes a VDPExactReLU; each batch-norm's running
    mean is then its input's mean over the refit frames (computed here by a hook on the
    unfused mean path); the trained actor is untouched."""
    from activeslam.agents import load_actor
    from activeslam.vdp import VDPELU, VDPExactReLU, mean_only

    script = benchmark_script("vdp_accuracy")
    actor = load_actor(CHECKPOINT)
    before = {k: v.clone() for k, v in actor.net.state_dict().items()}
    x = frames[:12]
    swapped = script.with_activation(actor, "exact-relu", x)
    assert script.with_activation(actor, "elu", x) is actor
    kinds = [type(m) for m in swapped.net.children()]
    assert VDPELU not in kinds and kinds.count(VDPExactReLU) == 10
    assert all(torch.equal(v, actor.net.state_dict()[k]) for k, v in before.items())
    norms = [m for m in swapped.net.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    inputs = []
    hooks = [m.register_forward_pre_hook(lambda m, a: inputs.append(a[0])) for m in norms]
    with torch.no_grad(), mean_only():
        swapped.net(x)
    for h in hooks:
        h.remove()
    for m, seen in zip(norms, inputs, strict=True):
        assert torch.allclose(m.running_mean, seen.mean.mean(dim=(0, 2, 3)), atol=1e-5)


def test_activation_rows_are_reported_per_noise(benchmark_script, capsys):
    script = benchmark_script("vdp_accuracy")
    res = script.main(["--quick", "--frames", "6", "--samples", "8", "--sigmas", "0.5",
                       "--checkpoints", "src/activeslam/models/original/bayes",
                       "--activations", "elu,exact-relu"])  # fmt: skip
    assert res["activations"] == ["elu", "exact-relu"]
    conditions = ["clean", "sigma=0.5", "clean / exact-relu", "sigma=0.5 / exact-relu"]
    assert list(res["pooled"]) == conditions
    assert any(r.startswith("| clean / exact-relu | S[a_hat,a_hat] (logit) |")
               for r in capsys.readouterr().out.splitlines())  # fmt: skip
