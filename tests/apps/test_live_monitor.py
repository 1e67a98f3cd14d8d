"""``evaluate --monitor``: calibration on epochs of their own seeds, flag rates per level,
and nothing changed without the option."""

import json

import jsonschema
import numpy as np
import pytest

from activeslam.apps.evaluation import EvalConfig
from activeslam.apps.evaluation.live_monitor import MonitorOption, calibration_config
from activeslam.apps.evaluation.sweep import evaluate_runs
from activeslam.cli import main
from activeslam.errors import ConfigError
from activeslam.results import EvaluationResult, read_result
from activeslam.results.schema import SCHEMA_DIR

TINY = dict(epochs=2, epoch_steps=10, robots=2, seed=3)


def _without_timing(doc):
    doc = {k: v for k, v in doc.items() if k not in ("wall_seconds", "live_monitor")}
    doc["levels"] = [{k: v for k, v in s.items() if k != "timing"} for s in doc["levels"]]
    return doc


def test_monitor_block_and_nothing_else_changes(tiny_checkpoints, tmp_path):
    ck, cfg = tiny_checkpoints["bayes"], EvalConfig(noise="gaussian", levels=(0.5,), **TINY)
    on, runs = evaluate_runs(ck, cfg, tmp_path / "on", monitor=MonitorOption("variance"))
    off, _ = evaluate_runs(ck, cfg, tmp_path / "off")
    doc_on = json.loads((tmp_path / "on" / "metrics.json").read_text())
    doc_off = json.loads((tmp_path / "off" / "metrics.json").read_text())
    assert "live_monitor" not in doc_off and off.live_monitor is None
    assert _without_timing(doc_on) == _without_timing(doc_off)
    block = doc_on["live_monitor"]
    assert block["signal"] == "variance" and block["false_alarm"] == 0.01
    assert [lv["label"] for lv in block["levels"]] == ["clean", "gaussian:0.5"]
    for lv, run in zip(block["levels"], runs, strict=True):
        assert 0.0 <= lv["flag_rate"] <= 1.0 and lv["frames"] == run.frame_variance.size
        flagged = np.mean(run.frame_variance.astype(np.float64) > block["threshold"])
        assert lv["flag_rate"] == pytest.approx(flagged)
    # calibrated on epochs of their own seed stream, none of the evaluation's
    calib = json.loads((tmp_path / "on" / "levels" / "monitor_clean.json").read_text())
    seeds = {r["env_seed"] for r in calib["result"]["records"]}
    assert not seeds & {r.env_seed for r in runs[0].records}
    assert block["calibration_seed"] == calibration_config(cfg).seed != cfg.seed
    with np.load(tmp_path / "on" / "levels" / "monitor_clean.npz") as z:
        v = z["frame_variance"].astype(np.float64)
    assert block["calibration_frames"] == v.size and block["calibration_epochs"] == 2
    assert block["threshold"] == pytest.approx(np.percentile(v, 99.0))
    # the block is typed: it validates and reads back
    jsonschema.validate(doc_on, json.loads((SCHEMA_DIR / "evaluation.schema.json").read_text()))
    back = read_result(tmp_path / "on" / "metrics.json", EvaluationResult)
    assert back.live_monitor == on.live_monitor and back.levels == on.levels
    assert read_result(tmp_path / "off" / "metrics.json", EvaluationResult).live_monitor is None


def test_cli_monitor(tiny_checkpoints, tmp_path, capsys):
    argv = ["evaluate", "--checkpoint", tiny_checkpoints["det"], "--noise", "gaussian",
            "--levels", "0.5", "--epochs", "2", "--epoch-steps", "8", "--robots", "2"]  # fmt: skip
    out = tmp_path / "ev"
    assert main([*argv, "--monitor", "entropy", "--monitor-false-alarm", "0.05",
                 "--out", str(out)]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "monitor entropy" in text and "false alarms" in text and "detected" in text
    block = json.loads((out / "metrics.json").read_text())["live_monitor"]
    assert block["signal"] == "entropy" and block["false_alarm"] == 0.05
    for bad in (["--monitor", "bogus"], ["--monitor", "trace"], ["--monitor-false-alarm", "0.1"],
                ["--monitor", "variance", "--monitor-false-alarm", "2"]):  # fmt: skip
        assert main([*argv, *bad, "--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err.strip()
        assert "monitor" in err and "\n" not in err
    assert main(["evaluate", "--checkpoint", "random", "--epochs", "1", "--epoch-steps", "4",
                 "--monitor", "variance", "--out", str(tmp_path / "base")]) == 2  # fmt: skip
    with pytest.raises(ConfigError, match="expected one of"):
        MonitorOption("mutual_info")
