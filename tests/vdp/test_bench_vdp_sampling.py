"""benchmarks/bench_vdp.py --sampling at tiny sizes: the estimators' keys, finite errors, and
the headline before the JSON line."""

from __future__ import annotations

import json
import math
import sys

import pytest
import torch

ROW = {"ms_b1", "ms_b16", "ratio_to_det_b16", "var_rel_err_median", "spearman"}


def _finite(v) -> bool:
    return isinstance(v, float | int) and math.isfinite(v)


def test_sampling_part_at_tiny_sizes(benchmark_script):
    script = benchmark_script("bench_vdp")
    res = script.sampling_benchmark(frames=6, reference=20, ts=(3,), grid=(2, 3, 5), rounds=3)
    assert (res["frames"], res["reference_samples"]) == (6, 20)
    for name in ("det", "vdp", "mc3", "mcdropout3"):
        assert ROW <= set(res[name]), name
        assert res[name]["ms_b1"] > 0 and res[name]["ms_b16"] > 0
    assert res["det"]["ratio_to_det_b16"] == 1.0 and res["det"]["var_rel_err_median"] is None
    for name in ("vdp", "mc3", "mcdropout3"):
        assert _finite(res[name]["var_rel_err_median"]), name
        assert _finite(res[name]["trace_rel_err_median"]), name
    assert res["mc3"]["repeats"] == res["mcdropout3"]["repeats"] == 6  # 20 // 3 blocks
    assert (res["mc3"]["against"], res["mcdropout3"]["against"]) == ("weight_mc", "dropout_mc")
    assert set(res["mc_error_by_T"]) == {"2", "3", "5"}
    assert all(_finite(e["var_rel_err_median"]) for e in res["mc_error_by_T"].values())
    assert (
        res["headline"].startswith("VDP costs ") and "weight sampling needs T = " in res["headline"]
    )
    json.dumps(res, allow_nan=False)


def test_matching_t_interpolates_and_flags_the_ends(benchmark_script):
    script = benchmark_script("bench_vdp")
    by_t = {str(t): {"var_rel_err_median": 1.0 / math.sqrt(t)} for t in (10, 30, 100)}
    z, how = script._matching_t(by_t, 1.0 / math.sqrt(20))
    assert z == pytest.approx(20, rel=1e-6) and "interpolation" in how
    z, how = script._matching_t(by_t, 0.05)
    assert z == pytest.approx(400) and "extrapolated" in how
    z, how = script._matching_t(by_t, 0.9)
    assert z == 10 and "above even T = 10" in how


def test_cli_prints_the_headline_then_the_json_line(benchmark_script, monkeypatch, capsys):
    script = benchmark_script("bench_vdp")
    argv = ["bench_vdp.py", "--sampling", "--threads", "1", "--frames", "3",
            "--reference-samples", "30", "--rounds", "1", "--allocator", "default"]  # fmt: skip
    monkeypatch.setattr(sys, "argv", argv)
    threads = torch.get_num_threads()
    try:
        script.main()
    finally:
        torch.set_num_threads(threads)
    lines = capsys.readouterr().out.strip().splitlines()
    res = json.loads(lines[-1])
    assert lines[-2] == res["headline"]
    assert {"det", "vdp", "mc10", "mc30", "mcdropout10", "mcdropout30"} <= set(res)
