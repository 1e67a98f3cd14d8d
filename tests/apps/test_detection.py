"""The detection study end to end on the tiny spec, its resume, and its spec errors."""

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from activeslam.apps.detection import load_detection_spec, run_detection
from activeslam.apps.detection.frames import FrameSet
from activeslam.apps.detection.run import drivers
from activeslam.errors import ConfigError


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("detect")
    return out, run_detection("tiny", out, progress=False)


def test_tiny_study_writes_tables_and_figures(tiny):
    out, outcome = tiny
    assert outcome.drivers == 2
    rows = list(csv.DictReader(open(out / "detection.csv")))
    keys = {(r["method"], r["signal"], r["shift"], r["level"], r["direction"]) for r in rows}
    assert ("bayes-vdp", "variance", "fgsm", "0.1", "high") in keys
    assert ("bayes-vdp", "variance", "fgsm", "0.1", "reversed") in keys
    assert ("det-softmax", "sigma_hat", "gaussian", "0.2", "high") in keys
    assert ("mc-dropout-10", "mutual_information", "novel", "house", "high") in keys
    assert {r["shift"] for r in rows} >= {"stealth_variance", "stealth_sigma_hat", "transfer_fgsm"}
    for r in rows:
        assert 0.0 <= float(r["auroc"]) <= 1.0
        assert 0.0 <= float(r["auroc_lo"]) <= float(r["auroc_hi"]) <= 1.0
    by_dir = {d: {(r["method"], r["signal"], r["shift"], r["level"]): float(r["auroc"])
                  for r in rows if r["direction"] == d} for d in ("high", "reversed")}  # fmt: skip
    assert by_dir["high"].keys() == by_dir["reversed"].keys()
    for k, v in by_dir["high"].items():
        assert v + by_dir["reversed"][k] == pytest.approx(1.0, abs=1e-9)
    assert "alarm on low (reversed)" in (out / "detection.md").read_text()
    assert (out / "figures" / "detection_roc.png").stat().st_size > 10_000
    assert (out / "figures" / "detection_snr.png").stat().st_size > 10_000


def test_sigma_hat_detects_strong_gaussian_noise(tiny):
    """Independent of any network: sigma = 0.2 m on 32x32 frames is plain to Immerkaer's
    estimator (the issue's open-loop AUROC 1.000 from sigma = 0.1)."""
    out, _ = tiny
    rows = list(csv.DictReader(open(out / "detection.csv")))
    (row,) = [
        r
        for r in rows
        if r["method"] == "det-softmax"
        and r["signal"] == "sigma_hat"
        and r["shift"] == "gaussian"
        and r["direction"] == "high"
    ]
    assert float(row["auroc"]) > 0.99


def test_frames_alternate_halves_within_each_epoch(tiny):
    out, _ = tiny
    fs = FrameSet.load(out / "frames" / "bayes-0" / "circuit2.npz")
    assert len(np.unique(fs.epoch)) == 4
    a, b = fs.half(0), fs.half(1)
    assert len(a.epoch) + len(b.epoch) == len(fs.epoch)
    assert set(a.epoch) == set(b.epoch)
    assert len(np.unique(fs.frames[:, 0, 16, 16])) > 4  # the epochs differ


def test_rerun_skips_finished_cases(tiny):
    out, _ = tiny
    before = {p: p.stat().st_mtime_ns for p in (out / "scores").rglob("*.npz")}
    run_detection("tiny", out, progress=False)
    after = {p: p.stat().st_mtime_ns for p in (out / "scores").rglob("*.npz")}
    assert before == after


def test_full_spec_parses_with_its_drivers():
    spec = load_detection_spec("detection")
    names = [d.name for d in drivers(spec)]
    assert names[:5] == [f"bayes-{k}" for k in range(5)]
    assert names[-1] == "det-ensemble"
    kinds = {c.name for c in spec.cases("bayes")}
    assert {
        "stealth_variance",
        "stealth_logit_variance",
        "stealth_sigma_hat",
        "smooth_pgd",
    } <= kinds


def test_bad_spec_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("networks: {det: [builtin:det]}\nmethods: [det-softmax]\nshifts: {fog: [1]}\n")
    with pytest.raises(ConfigError, match="shifts: unknown"):
        load_detection_spec(bad)
    r = subprocess.run([sys.executable, "-m", "activeslam.cli", "detect", str(bad), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "bad.yaml" in r.stderr
    assert not Path(tmp_path / "o" / "scores").exists()


def test_report_shows_the_detection_tables_and_figures(tiny, tmp_path):
    from activeslam.report.build import build_report

    out, _ = tiny
    page = build_report([out], tmp_path / "rep")
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "## Detection:" in md and "alarm on low (reversed)" in md
    assert (tmp_path / "rep" / "figures" / f"{out.name}_detection_roc.png").is_file()
    text = page.read_text()
    assert "<table>" in text and text.count("data:image/png;base64") == 2


def test_drivers_split_a_study_and_their_scores_merge(tiny, tmp_path):
    """A driver run alone writes exactly the score files the whole study wrote for it."""
    out, _ = tiny
    part = tmp_path / "part"
    run_detection("tiny", part, progress=False, drivers=["det-0"])
    mine = sorted(p.relative_to(part) for p in (part / "scores").rglob("*.npz"))
    theirs = sorted(p.relative_to(out) for p in (out / "scores").rglob("*.npz")
                    if "/det-0/" in p.as_posix())  # fmt: skip
    assert mine == theirs and mine
    for rel in mine:
        a, b = np.load(part / rel), np.load(out / rel)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])
    r = subprocess.run([sys.executable, "-m", "activeslam.cli", "detect", "tiny", "--out",
                        str(tmp_path / "o"), "--drivers", "bayes-9"], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 2 and "bayes-9" in r.stderr and not (tmp_path / "o").exists()
