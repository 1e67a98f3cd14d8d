"""The evaluation protocol: records, determinism, workers == serial, baselines, the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

import activeslam
from activeslam.apps.evaluation import EvalConfig, eval_seed, evaluate
from activeslam.apps.evaluation.summary import split_clean
from activeslam.apps.evaluation.sweep import evaluate_runs
from activeslam.cli import main
from activeslam.errors import ConfigError
from activeslam.results import EvaluationResult, read_result
from activeslam.robustness import auroc

TINY = dict(epochs=3, epoch_steps=12, robots=2, seed=5)


def _strip(result):
    return [{k: v for k, v in vars(s).items() if k != "timing"} for s in result.levels]


def test_workers_give_the_serial_results(tiny_checkpoints, tmp_path):
    ck = tiny_checkpoints["bayes"]
    cfg = EvalConfig(noise="gaussian", levels=(0.1, 0.5), **TINY)
    serial, runs1 = evaluate_runs(ck, cfg, tmp_path / "w1", workers=1)
    parallel, runs2 = evaluate_runs(ck, cfg, tmp_path / "w2", workers=2)
    assert _strip(serial) == _strip(parallel)
    for a, b in zip(runs1, runs2, strict=True):
        np.testing.assert_array_equal(a.frame_variance, b.frame_variance)
    assert (tmp_path / "w1" / "epochs.json").read_text() == (
        tmp_path / "w2" / "epochs.json"
    ).read_text()


def test_records_and_measures(tiny_checkpoints, tmp_path):
    cfg = EvalConfig(noise="fgsm", levels=(0.01,), **TINY)
    m, runs = evaluate_runs(tiny_checkpoints["bayes"], cfg, tmp_path)
    assert [s.label for s in m.levels] == ["clean", "fgsm:0.01"]
    recs = json.loads((tmp_path / "epochs.json").read_text())
    assert len(recs) == 2 * TINY["epochs"]
    assert {r["env_seed"] for r in recs if r["label"] == "clean"} == {
        eval_seed(5, "none", 0.0, e) for e in range(3)
    }
    clean, fgsm = m.levels
    assert clean.snr_db is None and clean.variance > 0
    # FGSM of eps on frames of RMS ~1.4 m: SNR ~ 20 log10(1.4 / 0.01) ~ 43 dB
    assert 35 < fgsm.snr_db < 50
    returns = [r["return"] for r in recs if r["label"] == "fgsm:0.01"]
    assert fgsm.return_.n == 3 and fgsm.return_.max == max(returns)
    assert fgsm.return_.mean == pytest.approx(np.mean(returns))
    # the monitor's AUROC: held-out clean frames against the level's, recomputed here
    _, held = split_clean(runs[0])
    assert fgsm.monitor.auroc == pytest.approx(auroc(held, runs[1].frame_variance))
    assert m.monitor.threshold > 0
    assert (tmp_path / "frames.npz").exists() and (tmp_path / "trajectories" / "clean.npz").exists()
    # what was written reads back as the same typed result
    assert read_result(tmp_path / "metrics.json", EvaluationResult).levels == m.levels
    # same config, same numbers
    assert _strip(evaluate(tiny_checkpoints["bayes"], cfg)) == _strip(m)


def test_override_with_calibrated_threshold(tiny_checkpoints, tmp_path):
    cfg = EvalConfig(noise="gaussian", levels=(0.5,), mode="override", threshold=None, **TINY)
    m = evaluate(tiny_checkpoints["bayes"], cfg, tmp_path)
    assert m.override_threshold == pytest.approx(m.monitor.threshold)
    recs = json.loads((tmp_path / "epochs.json").read_text())
    for s in m.levels:
        mine = [r for r in recs if r["label"] == s.label]
        rate = sum(r["overrides"] for r in mine) / sum(r["frames"] for r in mine)
        assert s.override_rate == pytest.approx(rate)


def test_det_agent_and_baselines(tiny_checkpoints):
    m = evaluate(tiny_checkpoints["det"], EvalConfig(noise="gaussian", levels=(0.2,), **TINY))
    assert m.agent == "det" and m.monitor is None
    assert all(s.variance == 0.0 for s in m.levels)
    for base in ("random", "forward", "frontier"):
        b = evaluate(base, EvalConfig(noise="gaussian", **TINY))
        assert b.agent == base and [s.label for s in b.levels] == ["clean"]
        assert b.levels[0].return_.n == 3


def test_bad_inputs(tmp_path):
    with pytest.raises(ConfigError, match="meta.json"):
        evaluate(tmp_path, EvalConfig(**TINY))
    with pytest.raises(ConfigError):
        EvalConfig(noise="salt")


def test_cli_evaluate(tiny_checkpoints, tmp_path, capsys):
    out = tmp_path / "ev"
    argv = ["evaluate", "--checkpoint", tiny_checkpoints["det"], "--noise", "fgsm",
            "--levels", "0.05", "--epochs", "2", "--epoch-steps", "10", "--robots", "2",
            "--seed", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["world"] == "circuit2" and [s["label"] for s in m["levels"]] == ["clean", "fgsm:0.05"]
    assert m["schema_version"] == 1 and m["kind"] == "activeslam-evaluate"
    assert "fgsm:0.05" in capsys.readouterr().out
    assert main(["evaluate", "--checkpoint", str(tmp_path), "--out", str(out)]) == 2
    assert main([*argv[:5], "--levels", "a,b", "--out", str(out)]) == 2
    fast = tmp_path / "fast"
    assert main([*argv[:-1], str(fast), "--no-variance"]) == 0
    assert json.loads((fast / "metrics.json").read_text())["levels"][0]["variance"] == 0
    refused = [*argv[:-1], str(tmp_path / "no"), "--no-variance", "--mode", "thompson"]
    assert main(refused) == 2 and "needs variance: true" in capsys.readouterr().err


def test_signal_aurocs(tiny_checkpoints):
    cfg = EvalConfig(noise="gaussian", levels=(0.5,), **TINY)
    bay, runs = evaluate_runs(tiny_checkpoints["bayes"], cfg)
    for s in bay.levels:
        assert set(s.signal_auroc) == {"variance", "entropy", "trace", "logit_variance",
                                       "logit_trace", "sigma_hat"}  # fmt: skip
        # the variance signal is the monitor's
        assert s.signal_auroc["variance"] == pytest.approx(s.monitor.auroc)
    _, held = split_clean(runs[0], runs[0].frame_signals["trace"])
    assert bay.levels[1].signal_auroc["trace"] == pytest.approx(
        auroc(held, runs[1].frame_signals["trace"])
    )
    assert set(bay.levels[0].signal_auroc.values()) == {0.5}
    det, runs = evaluate_runs(tiny_checkpoints["det"], cfg)
    assert all(set(s.signal_auroc) == {"entropy", "sigma_hat"} for s in det.levels)
    # sigma_hat is Immerkaer's estimate of the frame seen: sigma = 0.5 m noise is plain
    assert det.levels[1].signal_auroc["sigma_hat"] > 0.99
    h = runs[1].frame_signals["entropy"]
    assert h.shape == runs[1].frame_variance.shape
    assert np.all((h >= 0) & (h <= np.log(3) + 1e-6))


def test_every_acting_mode_evaluates_and_the_variance_modes_are_seeded(tiny_checkpoints):
    ck = tiny_checkpoints["bayes"]

    def returns(**kw):
        cfg = EvalConfig(noise="none", **{**TINY, **kw})
        return [r.return_ for r in evaluate_runs(ck, cfg)[1][0].records]

    greedy = returns(mode="greedy")
    assert returns(mode="risk-averse", risk=0.0) == greedy  # k = 0: argmax mu
    thompson = returns(mode="thompson")
    assert returns(mode="thompson") == thompson  # one seeded stream per robot-epoch
    assert len(returns(mode="risk-averse", risk=2.0)) == len(greedy)
    with pytest.raises(ConfigError, match="risk"):
        EvalConfig(mode="risk-averse", risk=-1.0)


@pytest.mark.parametrize("noise", ["none", "fgsm"])
def test_the_mean_path_alone_gives_the_same_epochs(noise):
    """variance=False (the search's scoring) drives the robots exactly as the full VDP
    pass does, on the shipped Bayes network over 100-step epochs; only the variances are
    gone. FGSM's attack still differentiates the full network."""
    ck = str(Path(activeslam.__file__).parent / "models" / "bayes")
    base = dict(epochs=2, epoch_steps=100, robots=2, seed=3, noise=noise, levels=(0.05,),
                include_clean=False)  # fmt: skip
    full = evaluate(ck, EvalConfig(**base)).levels[-1]
    mean = evaluate(ck, EvalConfig(**base, variance=False)).levels[-1]
    assert full.variance > 0 and mean.variance == 0
    assert mean.return_ == full.return_ and mean.collisions == full.collisions
    assert mean.coverage == full.coverage


def test_variance_false_is_refused_where_sigma_is_read():
    for bad in (dict(mode="thompson"), dict(mode="override"), dict(noise="stealth")):
        with pytest.raises(ConfigError, match="needs variance: true"):
            EvalConfig(variance=False, **bad)


def test_the_default_variance_stays_out_of_the_level_key():
    """Levels cached before the ``variance`` field existed keep their keys."""
    from activeslam.apps.evaluation.level_cache import level_key

    keep = level_key("forward", EvalConfig(), "none", 0.0, None)["config"]
    assert "variance" not in keep
    assert (
        level_key("forward", EvalConfig(variance=False), "none", 0.0, None)["config"]["variance"]
        is False
    )
