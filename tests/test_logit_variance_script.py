"""benchmarks/logit_variance.py runs on a few frames and prints its JSON line."""

from __future__ import annotations

import json
import math

STATS = ("logit_var_argmax", "logit_var_argmax_median", "logit_trace", "prob_var_argmax")


def test_logit_variance_script_prints_finite_statistics(benchmark_script, capsys):
    script = benchmark_script("logit_variance")
    res = script.main(["--frames", "8", "--sigma", "0.5", "--seed", "0"])
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line == res
    assert (line["frames"], line["sigma"], line["seed"]) == (8, 0.5, 0)
    for name in ("clean", "noisy"):
        for stat in STATS:
            value = line[f"{name}_{stat}"]
            assert math.isfinite(value) and value >= 0, (name, stat, value)
