"""benchmarks/logit_variance.py runs on a few frames and prints its JSON line."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "logit_variance.py"
STATS = ("logit_var_argmax", "logit_var_argmax_median", "logit_trace", "prob_var_argmax")


def _load_script():
    if not SCRIPT.exists():
        pytest.skip("an installed package: no benchmarks/ folder")
    spec = importlib.util.spec_from_file_location("logit_variance", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_logit_variance_script_prints_finite_statistics(capsys):
    script = _load_script()
    res = script.main(["--frames", "8", "--sigma", "0.5", "--seed", "0"])
    line = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert line == res
    assert (line["frames"], line["sigma"], line["seed"]) == (8, 0.5, 0)
    for name in ("clean", "noisy"):
        for stat in STATS:
            value = line[f"{name}_{stat}"]
            assert math.isfinite(value) and value >= 0, (name, stat, value)
