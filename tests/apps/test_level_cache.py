"""A killed sweep resumes from its finished levels; stale levels are run again."""

import importlib
import json
from dataclasses import replace

import numpy as np
import pytest

from activeslam.apps.evaluation import EvalConfig, evaluate
from activeslam.apps.evaluation.config import level_label
from activeslam.apps.evaluation.sweep import evaluate_runs

# the module that calls run_level (the package re-exports ``evaluate`` under its name)
ev = importlib.import_module("activeslam.apps.evaluation.sweep")

TINY = dict(epochs=3, epoch_steps=12, robots=2, seed=5)


def _strip(result):
    return [{k: v for k, v in vars(s).items() if k != "timing"} for s in result.levels]


def _count_runs(monkeypatch) -> list[str]:
    calls: list[str] = []
    real = ev.run_level

    def counting(checkpoint, cfg, noise, level, threshold=None):
        calls.append(level_label(noise, level))
        return real(checkpoint, cfg, noise, level, threshold)

    monkeypatch.setattr(ev, "run_level", counting)
    return calls


def test_resume_runs_only_the_missing_level(tiny_checkpoints, tmp_path, monkeypatch):
    ck = tiny_checkpoints["bayes"]
    cfg = EvalConfig(noise="gaussian", levels=(0.1, 0.5), **TINY)
    full, full_runs = evaluate_runs(ck, cfg, tmp_path / "full")
    out = tmp_path / "killed"
    evaluate(ck, cfg, out)
    # as if killed while the last level ran: its files are gone, a partial write is left
    (out / "levels" / "gaussian_0.5.json").unlink()
    (out / "levels" / "gaussian_0.5.json.part").write_text("{trunc")
    (out / "metrics.json").unlink()
    calls = _count_runs(monkeypatch)
    resumed, runs = evaluate_runs(ck, cfg, out)
    assert calls == ["gaussian:0.5"]
    assert _strip(resumed) == _strip(full)
    assert (out / "epochs.json").read_text() == (tmp_path / "full" / "epochs.json").read_text()
    for a, b in zip(runs, full_runs, strict=True):
        np.testing.assert_array_equal(a.frame_variance, b.frame_variance)
        np.testing.assert_array_equal(a.trajectory["poses"], b.trajectory["poses"])
    # a complete rerun runs nothing
    calls.clear()
    evaluate(ck, cfg, out, workers=2)
    assert calls == []


def test_levels_under_another_key_are_run_again(tiny_checkpoints, tmp_path, monkeypatch):
    ck = tiny_checkpoints["det"]
    out = tmp_path / "run"
    evaluate(ck, EvalConfig(noise="gaussian", levels=(0.1,), **TINY), out)
    calls = _count_runs(monkeypatch)
    other_seed = EvalConfig(noise="gaussian", levels=(0.1,), **{**TINY, "seed": 6})
    m = evaluate(ck, other_seed, out)
    assert calls == ["clean", "gaussian:0.1"]
    assert _strip(m) == _strip(evaluate(ck, other_seed))
    # another checkpoint in the same directory: run again too
    calls.clear()
    evaluate(tiny_checkpoints["bayes"], other_seed, out)
    assert calls == ["clean", "gaussian:0.1"]
    stored = json.loads((out / "levels" / "clean.json").read_text())
    assert stored["key"]["config"]["seed"] == 6


def test_batch_size_changes_only_float_rounding(tiny_checkpoints, tmp_path, monkeypatch):
    """robots only batches robot-epochs: each epoch's numbers stay up to the float rounding
    of the batched network; being in the key, a new batch size runs the levels again."""
    ck = tiny_checkpoints["bayes"]
    _, one = evaluate_runs(ck, EvalConfig(noise="gaussian", levels=(0.2,), **{**TINY, "robots": 1}))
    three = EvalConfig(noise="gaussian", levels=(0.2,), **{**TINY, "robots": 3})
    _, m = evaluate_runs(ck, three, tmp_path / "r3")
    for a, b in zip(m, one, strict=True):
        for ra, rb in zip(a.records, b.records, strict=True):
            assert replace(ra, variance=0.0) == replace(rb, variance=0.0)
            assert ra.variance == pytest.approx(rb.variance, rel=1e-4)
    calls = _count_runs(monkeypatch)
    evaluate(ck, EvalConfig(noise="gaussian", levels=(0.2,), **TINY), tmp_path / "r3")
    assert calls == ["clean", "gaussian:0.2"]


def test_override_sweep_keeps_its_calibration_level(tiny_checkpoints, tmp_path, monkeypatch):
    ck = tiny_checkpoints["bayes"]
    cfg = EvalConfig(noise="gaussian", levels=(0.5,), mode="override", threshold=None, **TINY)
    first = evaluate(ck, cfg, tmp_path)
    assert {p.name for p in (tmp_path / "levels").glob("*.json")} == {
        "calibration_clean.json",
        "override_clean.json",
        "override_gaussian_0.5.json",
    }
    calls = _count_runs(monkeypatch)
    again = evaluate(ck, cfg, tmp_path)
    assert calls == []
    assert again.override_threshold == first.override_threshold
    assert _strip(again) == _strip(first)


def test_workers_resume_and_broken_files_count_as_missing(tiny_checkpoints, tmp_path, monkeypatch):
    ck = tiny_checkpoints["det"]
    cfg = EvalConfig(noise="gaussian", levels=(0.1, 0.3, 0.5), **TINY)
    full, full_runs = evaluate_runs(ck, cfg, tmp_path / "full")
    out = tmp_path / "run"
    evaluate(ck, cfg, out)
    levels = out / "levels"
    (levels / "gaussian_0.1.json").unlink()  # killed before this level finished
    (levels / "gaussian_0.3.npz").write_bytes(b"PK\x03\x04 truncated")  # a corrupt archive
    # arrays of another key next to this JSON (as if killed between two stores)
    other = EvalConfig(noise="gaussian", levels=(0.5,), **{**TINY, "seed": 9})
    evaluate(ck, other, tmp_path / "other")
    (levels / "gaussian_0.5.npz").write_bytes(
        (tmp_path / "other/levels/gaussian_0.5.npz").read_bytes()
    )
    resumed, runs = evaluate_runs(ck, cfg, out, workers=2)  # the three run again, in the pool
    assert _strip(resumed) == _strip(full)
    for a, b in zip(runs, full_runs, strict=True):
        np.testing.assert_array_equal(a.frame_variance, b.frame_variance)
        np.testing.assert_array_equal(a.frame_signals["entropy"], b.frame_signals["entropy"])
    calls = _count_runs(monkeypatch)
    evaluate(ck, cfg, out)
    assert calls == []


def test_two_noises_share_one_clean_level_through_one_levels_dir(tiny_checkpoints, tmp_path,
                                                                 monkeypatch):  # fmt: skip
    ck = tiny_checkpoints["bayes"]
    shared = tmp_path / "levels"
    gauss = EvalConfig(noise="gaussian", levels=(0.1,), **TINY)
    fgsm = EvalConfig(noise="fgsm", levels=(0.01,), pgd_steps=3, **TINY)
    evaluate(ck, gauss, tmp_path / "gaussian", levels_dir=shared)
    calls = _count_runs(monkeypatch)
    m = evaluate(ck, fgsm, tmp_path / "fgsm", levels_dir=shared)
    assert calls == ["fgsm:0.01"]  # the clean level was the Gaussian run's
    assert not (tmp_path / "fgsm" / "levels").exists()
    calls.clear()
    alone = evaluate(ck, fgsm)  # no cache: the clean level is run, and equal
    assert calls == ["clean", "fgsm:0.01"]
    assert _strip(m) == _strip(alone)
