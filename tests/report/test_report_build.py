"""The report: thesis-format tables (MD, CSV, HTML), figures, several seeds, the CLI;
evaluation runs read back as typed records, an older schema refused in one line."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from activeslam.apps.evaluation import EvalConfig, evaluate
from activeslam.cli import main
from activeslam.errors import ResultError
from activeslam.report.build import build_report
from activeslam.report.collect import collect
from activeslam.report.tables import THESIS_ROWS
from activeslam.results import EpochRecord, EvaluationResult

TINY = dict(epochs=2, epoch_steps=10, robots=2)


@pytest.fixture(scope="module")
def runs(tiny_checkpoints, tmp_path_factory):
    root = tmp_path_factory.mktemp("evals")
    dirs = []
    for agent in ("bayes", "det"):
        for seed in (0, 1):
            d = root / f"{agent}_gaussian_{seed}"
            evaluate(tiny_checkpoints[agent],
                     EvalConfig(noise="gaussian", levels=(0.1, 0.5), seed=seed, **TINY), d)  # fmt: skip
            dirs.append(d)
        d = root / f"{agent}_fgsm"
        evaluate(tiny_checkpoints[agent], EvalConfig(noise="fgsm", levels=(0.05,), **TINY), d)
        dirs.append(d)
    d = root / "forward"
    evaluate("forward", EvalConfig(noise="none", **TINY), d)
    dirs.append(d)
    return dirs


def _table_rows(md: str, heading: str) -> dict[str, list[str]]:
    block = md.split(heading, 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in block.splitlines():
        if line.startswith("| ") and not line.startswith("| |"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0]] = cells[1:]
        elif line.startswith("| |"):
            rows["header"] = [c.strip() for c in line.strip("|").split("|")][1:]
    return rows


def test_report_tables_in_thesis_format(runs, tmp_path):
    page = build_report(runs, tmp_path)
    md = (tmp_path / "report.md").read_text()
    html = page.read_text()
    gauss = _table_rows(md, "Gaussian noise (thesis Table 4.1)")
    assert gauss["header"] == ["clean", "gaussian:0.1", "gaussian:0.5"]
    assert list(gauss)[1 : 1 + len(THESIS_ROWS)] == list(THESIS_ROWS)
    # two seeds: mean ± CI half-width
    assert "±" in gauss["(Bay)Avg"][1] and "±" in gauss["(DET)Avg"][2]
    assert gauss["(forward)Avg"][0] == gauss["(forward)Avg"][2] != "-"
    # AUROC of the other warning signals; the clean column is clean vs held-out clean
    assert gauss["(Bay)AUROC H(mu)"][0].startswith("0.500")
    assert gauss["(Bay)AUROC tr Sigma"][2] != "-" and gauss["(DET)AUROC H(mu)"][2] != "-"
    fgsm = _table_rows(md, "FGSM attacks (thesis Table 4.2)")
    assert fgsm["header"] == ["clean", "fgsm:0.05"] and "[" in fgsm["(Bay)Avg"][1]  # one seed: CI
    for row in THESIS_ROWS:
        assert f"<th>{row}</th>" in html
    assert html.count("data:image/png;base64,") >= 4 and "<img" in html
    with open(tmp_path / "tables" / "gaussian.csv") as fh:
        got = list(csv.DictReader(fh))
    bay = [r for r in got if r["row"] == "(Bay)Avg" and r["level"] == "gaussian:0.5"]
    assert bay and bay[0]["n_seeds"] == "2"
    meta = json.loads((tmp_path / "metrics.json").read_text())
    # both noises next to the thesis's tables
    assert meta["thesis_comparisons"] == {
        n: f"tables/{n}_vs_thesis.md" for n in ("gaussian", "fgsm")
    }
    vs = _table_rows(md, "ours against the thesis's Table 4.1")
    assert vs["(Bay)Avg (thesis)"][0] == "916.3" and vs["(Bay)Avg (ours)"][0] == "-"  # no 1e-4
    assert vs["(Bay)Avg (ours)"][2] == gauss["(Bay)Avg"][1]  # sigma 0.1, with its interval
    assert vs["header"][-1] == "0.1 -> 0.5, %" and vs["(Bay)Avg (ours)"][-1] != "-"
    figs = set(meta["figures"])
    for name in ("fig4_3_gaussian_per_agent", "fig4_4_gaussian_both", "fig4_5_fgsm_per_agent",
                 "fig4_7_variance_vs_snr", "fig4_8_reward_vs_snr", "trajectory_bayes_gaussian"):  # fmt: skip
        assert f"figures/{name}.png" in figs
        assert (tmp_path / "figures" / f"{name}.svg").exists()


def test_report_training_curves_and_cli(runs, tiny_checkpoints, tmp_path):
    from pathlib import Path

    train_dir = Path(tiny_checkpoints["bayes"]).parent
    assert main(["report", str(runs[0]), str(train_dir), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "figures" / "fig4_1_training.png").exists()
    assert (tmp_path / "report.html").exists() and (tmp_path / "report.md").exists()
    assert main(["report", str(tmp_path / "nothing"), "--out", str(tmp_path / "r")]) == 2


def test_training_curve_leaves_out_a_trailing_partial_epoch():
    from activeslam.report.figures import full_epochs

    rows = [{"step": s, "epoch/return_mean": r} for s, r in ((24000, 1.0), (48000, 2.0),
                                                              (72000, 3.0), (84000, 0.5))]  # fmt: skip
    assert [r["step"] for r in full_epochs(rows)] == [24000, 48000, 72000]
    assert full_epochs(rows[:3]) == rows[:3]


def test_collect_reads_typed_records(runs):
    evals, trains = collect(runs[:1] + runs[-1:])
    assert trains == [] and [r.agent for r in evals] == ["bayes", "forward"]
    bayes = evals[0]
    assert isinstance(bayes.result, EvaluationResult) and bayes.result.epoch_steps == 10
    assert [s.label for s in bayes.levels] == ["clean", "gaussian:0.1", "gaussian:0.5"]
    assert bayes.level("gaussian:0.5").return_.n == 2 and bayes.level("nope") is None
    assert len(bayes.records) == 3 * 2 and all(isinstance(x, EpochRecord) for x in bayes.records)


def test_an_evaluation_of_an_older_schema_is_one_line_exit_2(runs, tmp_path, capsys):
    old = tmp_path / "old_eval"
    shutil.copytree(runs[0], old)
    metrics = json.loads((old / "metrics.json").read_text())
    del metrics["schema_version"]
    (old / "metrics.json").write_text(json.dumps(metrics))
    with pytest.raises(ResultError, match="no schema_version"):
        collect([old])
    assert main(["report", str(old), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert "no schema_version" in err and "\n" not in err and "KeyError" not in err
    metrics["schema_version"] = 1
    metrics["levels"][0]["return"].pop("mean")  # a renamed field: named, not a KeyError
    (old / "metrics.json").write_text(json.dumps(metrics))
    with pytest.raises(ResultError, match=r"levels\[0\]\.return: missing field 'mean'"):
        collect([old])


def test_zoo_networks_are_training_runs_grouped_by_method():
    """The package's zoo holds exported networks with their epochs.csv: the report reads
    each as a training run of its method (split Bayes is ``bayes``)."""
    from activeslam.report.collect import train_method
    from activeslam.report.figures import seed_band

    zoo = Path(__file__).resolve().parents[2] / "src" / "activeslam" / "models" / "zoo"
    _, trains = collect([zoo])
    assert sorted(Path(t.path) for t in trains) == sorted(
        p.parent for p in zoo.glob("*/seed*/epochs.csv")
    )
    assert all(t.method == Path(t.path).parent.name for t in trains)  # zoo/<method>/seed<k>
    methods = [t.method for t in trains]
    assert [methods.count(m) for m in ("bayes", "det", "explorer-bayes", "explorer-det")] == [
        5,
        5,
        3,
        3,
    ]
    assert train_method("bayes", {"a2c": {"objective": "thesis"}}) == "bayes-thesis"
    assert train_method("det", {"a2c": {"objective": "thesis"}}) == "det"
    explore = {"env": {"reward": {"preset": "exploration", "crash_penalty": -5.0}}}
    assert train_method("det", explore) == "explorer-det"
    det = [t for t in trains if t.method == "det"]
    steps, mean, half = seed_band(det)
    ret = np.array([[r["epoch/return_mean"] for r in t.rows if r["step"] in steps] for t in det])
    assert ret.shape == (5, len(steps)) and len(steps) >= 10
    np.testing.assert_allclose(mean, ret.mean(axis=0))
    ref = stats.t.ppf(0.975, 4) * ret.std(axis=0, ddof=1) / np.sqrt(5)
    np.testing.assert_allclose(half, ref)


def test_seed_band_interpolates_onto_the_shared_steps():
    from activeslam.report.collect import TrainRun
    from activeslam.report.figures import seed_band

    a = TrainRun(Path("a"), "det", [{"step": s, "epoch/return_mean": s / 10} for s in (10, 20, 30)])
    b = TrainRun(
        Path("b"), "det", [{"step": s, "epoch/return_mean": s - 12.0} for s in (12, 22, 28)]
    )
    steps, mean, half = seed_band([a, b])
    np.testing.assert_array_equal(steps, [10, 20])  # b stops at 28
    np.testing.assert_allclose(mean, [0.5, 5.0])  # b: held at 0 before 12, then 8 at 20
    assert np.all(np.isnan(seed_band([a])[2]))
