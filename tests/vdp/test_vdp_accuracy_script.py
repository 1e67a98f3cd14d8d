"""benchmarks/vdp_accuracy.py: a --quick run on the shipped actor prints its tables and a
JSON line of finite figures."""

from __future__ import annotations

import json
import math

import pytest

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
