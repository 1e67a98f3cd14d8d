"""``activeslam tune``: search specs, and a tiny ASHA search end to end on a local Ray."""

import json
import math
import shutil
import subprocess
import sys

import pytest
import yaml

from activeslam.apps.tuning import load_tune_spec
from activeslam.apps.tuning.trial import nested, trial_config
from activeslam.errors import ConfigError


def test_the_builtin_search_covers_the_issues_space():
    spec = load_tune_spec("objectives")
    assert set(spec.objectives) == {"thesis", "thesis-inside", "code"} and spec.trials >= 24
    assert spec.max_steps >= 100_000 and spec.budgets[-1] == spec.max_steps
    scoring = spec.eval_config()
    assert scoring.mode == "greedy" and scoring.noise == "none" and not scoring.variance
    assert {"a2c.nll_weight", "a2c.kl_weight", "network.rho_init", "a2c.nll_eps",
            "a2c.adam_lr", "a2c.normalize_advantages"} <= set(spec.space)  # fmt: skip


def test_a_sampled_configuration_becomes_a_training_config():
    spec = load_tune_spec("objectives")
    cfg = trial_config(spec, {"objective": "thesis-inside", "a2c.kl_weight": 1e-5,
                              "network.rho_init": -5.0})  # fmt: skip
    assert cfg.agent == "bayes" and cfg.a2c.objective == "thesis-inside"
    assert cfg.a2c.kl_weight == 1e-5 and cfg.network.rho_init == -5.0
    assert cfg.steps == spec.max_steps and cfg.threads == 1
    assert nested({"a.b.c": 1, "a.d": 2}) == {"a": {"b": {"c": 1}, "d": 2}}


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("objectives: [elbo]\n", "objectives"),
        ("space: {a2c.kl_wieght: {choice: [1]}}\n", "space.a2c.kl_wieght"),
        ("space: {a2c.kl_weight: {normal: [0, 1]}}\n", "space.a2c.kl_weight"),
        ("space: {a2c.kl_weight: {loguniform: [0, 1]}}\n", "loguniform"),
        ("space: {a2c.kl_weight: {uniform: [2, 1]}}\n", "uniform"),
        ("report_every: 0\n", "report_every"),
        ("reduction_factor: 1\n", "reduction_factor"),
    ],
)
def test_a_bad_search_spec_names_its_field(tmp_path, text, field):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_tune_spec(p)


def test_a_tiny_search_runs_and_resumes(tmp_path):
    pytest.importorskip("ray.tune", reason="the ray extra (activeslam[ray]) is part of dev")
    cmd = [sys.executable, "-m", "activeslam.cli", "tune", "tiny", "--out", str(tmp_path),
           "--cpus", "2", "--quiet"]  # fmt: skip
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert first.returncode == 0, first.stdout + first.stderr
    table = (tmp_path / "thesis" / "trials.csv").read_text().splitlines()
    assert len(table) == 1 + 3 and table[0].startswith("objective,trial,")
    best = yaml.safe_load((tmp_path / "thesis" / "best.yaml").read_text())
    assert best["steps"] == 512 and math.isfinite(best["final_return"])
    assert best["overrides"]["a2c"]["objective"] == "thesis"
    md = (tmp_path / "tuning.md").read_text()
    forward = json.loads((tmp_path / "reference" / "forward.json").read_text())["return_mean"]
    assert f"Forward-only driving scores {forward:.0f}" in md and "- `thesis`" in md
    assert len((tmp_path / "tuning.csv").read_text().splitlines()) == 1 + 3
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout + again.stderr
    assert (tmp_path / "thesis" / "trials.csv").read_text().splitlines() == table
    # Ray's state lost: a fresh experiment adopts the kept records instead of adding 3 more
    shutil.rmtree(tmp_path / "ray")
    fresh = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert fresh.returncode == 0, fresh.stdout + fresh.stderr
    rows = (tmp_path / "thesis" / "trials.csv").read_text().splitlines()
    assert len(rows) == len(table) and sorted(r.split(",")[1] for r in rows[1:]) == sorted(
        r.split(",")[1] for r in table[1:]
    )


def _rows(*finals, steps=100_000):
    return [{"objective": "thesis", "trial": f"t{i}", "steps": steps, "final_return": f}
            for i, f in enumerate(finals)]  # fmt: skip


def test_the_verdict_compares_the_best_full_budget_trial_with_forward_only(tmp_path):
    from activeslam.apps.tuning.tables import tuning_markdown, write_tuning_tables

    spec = load_tune_spec("objectives")
    rows = {"thesis": _rows(900.0, 1200.0), "thesis-inside": _rows(700.0),
            "code": _rows(1500.0, steps=25_000)}  # fmt: skip
    md = tuning_markdown(rows, spec, forward=1000.0)
    assert "`thesis` learns with these settings" in md and "`t1` 1200" in md
    assert "`thesis-inside` does not learn in this space" in md
    assert "`code`: 1 of 24 trials started, 0 at 100000 steps; none has" in md
    assert "(search unfinished)" in md  # 2 of 24 trials
    full = {"thesis": _rows(*[900.0] * 23) + _rows(0.0, steps=0)}
    assert "1 not yet scored" in tuning_markdown(full, spec, forward=1000.0)
    write_tuning_tables(tmp_path, spec, rows, 1000.0)
    lines = (tmp_path / "tuning.csv").read_text().splitlines()
    assert lines[0] == "objective,trial,steps,final_return" and len(lines) == 5


def test_objectives_are_paired_on_the_configurations_both_scored():
    from scipy import stats

    from activeslam.apps.tuning.tables import objective_pairs, tuning_markdown

    spec = load_tune_spec("objectives")
    keys = list(spec.space)

    def row(objective, config, score):
        return {"objective": objective, "trial": f"x_{config:05d}",
                **{k: float(config + j) for j, k in enumerate(keys)},
                "return@25000": score, "steps": 25_000, "final_return": score}  # fmt: skip

    thesis = [row("thesis", i, s) for i, s in enumerate([1000.0, 1500.0, 900.0, 1200.0, 800.0])]
    code = [row("code", i, s) for i, s in enumerate([1300.0, 1400.0, 1250.0, math.nan])]
    code.append(row("code", 7, 2000.0))  # a configuration thesis never drew
    (pair,) = objective_pairs({"thesis": thesis, "code": code}, spec)
    x, y = [1000.0, 1500.0, 900.0], [1300.0, 1400.0, 1250.0]
    ci = stats.ttest_rel(x, y).confidence_interval(0.95)
    assert (pair["a"], pair["b"], pair["configurations"], pair["a_higher"]) == (
        "thesis",
        "code",
        3,
        1,
    )
    assert pair["difference"] == pytest.approx(-550.0 / 3)
    assert pair["ci95"] == pytest.approx((ci.low, ci.high))
    assert pair["p"] == pytest.approx(0.5)  # 4 of the 8 sign flips are as extreme
    md = tuning_markdown({"thesis": thesis, "code": code}, spec, forward=1000.0)
    assert "| `thesis` | `code` | 3 | -183 [" in md and "| 1 of 3 |" in md
    assert objective_pairs({"thesis": thesis, "code": code[3:]}, spec) == []  # < 2 shared
    whole = [r | {"return@25000": int(r["return@25000"])} for r in thesis]  # JSON may hold ints
    assert objective_pairs({"thesis": whole, "code": code}, spec) == [pair]


def test_a_diverging_trial_is_recorded_as_diverged_not_raised(tmp_path, monkeypatch):
    """Training that diverges ends the trial with ``diverged.json`` (the step its log
    reached) and no score; a restored trial does not train again; the tables say so."""
    import activeslam.apps.tuning.trial as trial_mod
    from activeslam.agents.trainer import TrainingDivergedError
    from activeslam.apps.tuning.run import trial_rows
    from activeslam.apps.tuning.tables import tuning_markdown
    from activeslam.apps.tuning.trial import SearchSetup, run_trial

    calls = []

    def diverge(cfg, out):
        calls.append(cfg.steps)
        out.mkdir(parents=True, exist_ok=True)
        (out / "log.jsonl").write_text('{"step": 4096}\n')
        raise TrainingDivergedError("training diverged at step 4096: train/nll is nan")

    monkeypatch.setattr(trial_mod, "train_or_resume", diverge)
    spec = load_tune_spec("objectives")
    setup, reports = SearchSetup(spec, tmp_path), []
    config = {"objective": "thesis", "network.rho_init": -4.0}
    for _ in range(2):
        run_trial(config, setup, "t0", reports.append)
    assert calls == [spec.budgets[0]] and reports == []
    stored = json.loads((tmp_path / "thesis" / "trials" / "t0" / "diverged.json").read_text())
    assert stored["steps"] == 4096 and "train/nll is nan" in stored["error"]
    (row,) = trial_rows(tmp_path, spec, "thesis")
    assert row["status"] == "diverged" and row["diverged_at"] == 4096 and row["steps"] == 0
    md = tuning_markdown({"thesis": [row]}, spec, forward=1000.0)
    assert "1 diverged" in md and "not yet scored" not in md


def test_the_snapshot_keeps_scores_divergences_and_best_configs(tmp_path, benchmark_script):
    search, dest = tmp_path / "search", tmp_path / "docs"
    for trial, files in {"a": {"evals.json": {"25000": 900.0}},
                         "b": {"diverged.json": {"steps": 512, "error": "x"}}}.items():  # fmt: skip
        d = search / "thesis" / "trials" / trial
        d.mkdir(parents=True)
        (d / "params.json").write_text(json.dumps({"objective": "thesis", "a2c.kl_weight": 1e-3}))
        for name, data in files.items():
            (d / name).write_text(json.dumps(data))
    (search / "thesis" / "best.yaml").write_text("objective: thesis\n")
    (search / "reference").mkdir()
    (search / "reference" / "forward.json").write_text('{"return_mean": 800.0}')
    assert (
        benchmark_script("tune_snapshot").main(["--search", str(search), "--dest", str(dest)]) == 0
    )
    assert (dest / "tuning" / "thesis" / "b" / "diverged.json").is_file()
    assert (dest / "tuning" / "thesis" / "best.yaml").read_text() == "objective: thesis\n"
    csv_rows = (dest / "tuning.csv").read_text().splitlines()
    assert len(csv_rows) == 3 and "status" in csv_rows[0] and ",diverged," in csv_rows[2]
    assert "1 diverged" in (dest / "tuning.md").read_text()


def test_best_yaml_comes_only_from_a_trial_scored_at_the_full_budget(tmp_path):
    from activeslam.apps.tuning.run import _write

    rows = [{"objective": "thesis", "trial": "t0", "a2c.kl_weight": 1e-3, "steps": 25_000,
             "final_return": 2000.0},
            {"objective": "thesis", "trial": "t1", "a2c.kl_weight": 1e-5, "steps": 100_000,
             "final_return": 1500.0}]  # fmt: skip
    rows.sort(key=lambda r: -r["steps"])
    _write(tmp_path, rows, 100_000)
    best = yaml.safe_load((tmp_path / "best.yaml").read_text())
    assert best["trial"] == "t1" and best["overrides"]["a2c"]["kl_weight"] == 1e-5
    _write(tmp_path, [r for r in rows if r["trial"] == "t0"], 100_000)
    assert (tmp_path / "trials.csv").is_file() and not (tmp_path / "best.yaml").exists()


@pytest.mark.parametrize("names", ["", " , ", "thesis,cod"])
def test_a_bad_objectives_option_is_one_line_and_exit_2(tmp_path, names, capsys):
    """``--objectives ''`` names none (not every objective: hours of search); a typo names
    one the spec lacks. Both stop before Ray starts, and nothing is written."""
    from activeslam.cli import main

    assert main(["tune", "tiny", "--out", str(tmp_path / "out"), "--objectives", names]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln]
    assert len(err) == 1 and "--objectives" in err[0], err
    assert not (tmp_path / "out" / "spec.yaml").exists()


def test_a_trial_that_diverged_after_a_rung_reports_that_rung_again(tmp_path, monkeypatch):
    import activeslam.apps.tuning.trial as trial_mod
    from activeslam.agents.trainer import TrainingDivergedError
    from activeslam.apps.tuning.trial import SearchSetup, run_trial

    spec = load_tune_spec("objectives")
    first, second = spec.budgets[:2]

    def train_once_then_diverge(cfg, out):
        out.mkdir(parents=True, exist_ok=True)
        (out / "log.jsonl").write_text(f'{{"step": {cfg.steps}}}\n')
        if cfg.steps > first:
            raise TrainingDivergedError("train/nll is nan")

    monkeypatch.setattr(trial_mod, "train_or_resume", train_once_then_diverge)
    monkeypatch.setattr(trial_mod, "_score", lambda checkpoint, spec: 1234.0)
    setup = SearchSetup(spec, tmp_path)
    for _ in range(2):
        reports = []
        run_trial({"objective": "thesis"}, setup, "t0", reports.append)
        assert reports == [{"eval_return": 1234.0, "steps": first}]
    stored = json.loads((tmp_path / "thesis" / "trials" / "t0" / "diverged.json").read_text())
    assert stored["steps"] == second


def test_objectives_limit_the_search_and_the_tables_keep_every_recorded_one(tmp_path, monkeypatch):
    """``--objectives code``: only code is searched; thesis's trials already in OUT (a
    search restored from its committed records) still enter the tables."""
    import activeslam.apps.tuning.run as run_mod
    from activeslam.errors import ConfigError

    searched = []
    monkeypatch.setattr(
        run_mod, "_search", lambda spec, objective, *a, **k: searched.append(objective)
    )
    d = tmp_path / "thesis" / "trials" / "t0"
    d.mkdir(parents=True)
    (d / "params.json").write_text(json.dumps({"objective": "thesis", "a2c.kl_weight": 1e-3}))
    (d / "evals.json").write_text(json.dumps({"25000": 900.0, "100000": 1300.0}))
    (tmp_path / "reference").mkdir()
    (tmp_path / "reference" / "forward.json").write_text('{"return_mean": 800.0}')
    tables = run_mod.run_tune("objectives", tmp_path, objectives=["code"])
    assert searched == ["code"]
    assert [r["trial"] for r in tables["thesis"]] == ["t0"] and tables["code"] == []
    assert yaml.safe_load((tmp_path / "thesis" / "best.yaml").read_text())["trial"] == "t0"
    assert "`thesis` learns with these settings" in (tmp_path / "tuning.md").read_text()
    with pytest.raises(ConfigError, match=r"--objectives: unknown \['cod'\]"):
        run_mod.run_tune("objectives", tmp_path, objectives=["cod"])
    with pytest.raises(ConfigError, match=r"--objectives: empty"):
        run_mod.run_tune("objectives", tmp_path, objectives=[])


def test_a_fresh_search_adopts_the_kept_record_of_the_same_sample(tmp_path, monkeypatch):
    """Ray's state lost: trial ``new_00001`` with the configuration of kept record
    ``old_00001`` reports its scores and goes on in that record; a record of another
    sample index or another configuration is not adopted."""
    import activeslam.apps.tuning.trial as trial_mod
    from activeslam.apps.tuning.trial import SearchSetup, run_trial, trial_dir

    spec = load_tune_spec("objectives")
    config = {"objective": "code", "a2c.adam_lr": 2.279e-4, "a2c.normalize_advantages": True}
    kept = {"old_00001": config, "old_00002": config,
            "old2_00001": {**config, "a2c.adam_lr": 3e-4}}  # fmt: skip
    for name, params in kept.items():
        d = tmp_path / "code" / "trials" / name
        d.mkdir(parents=True)
        (d / "params.json").write_text(json.dumps(params))
        (d / "evals.json").write_text(json.dumps({str(spec.budgets[0]): 1500.0}))
    trained = []
    monkeypatch.setattr(trial_mod, "train_or_resume", lambda cfg, out: trained.append(out))
    monkeypatch.setattr(trial_mod, "_score", lambda checkpoint, spec: 1000.0)
    reports = []
    run_trial(config, SearchSetup(spec, tmp_path), "new_00001", reports.append)
    old = tmp_path / "code" / "trials" / "old_00001"
    assert reports[0] == {"eval_return": 1500.0, "steps": spec.budgets[0]}
    assert trained and all(out == old / "train" for out in trained)
    assert not (tmp_path / "code" / "trials" / "new_00001").exists()
    assert trial_dir(tmp_path, config, "new_00003").name == "new_00003"
    assert trial_dir(tmp_path, {**config, "a2c.adam_lr": 1e-4}, "x_00001").name == "x_00001"
