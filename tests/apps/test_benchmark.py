"""``activeslam benchmark`` on a CI-sized suite: files, paired episodes, metrics, resuming."""

import csv
import json
import math

import pytest

from activeslam.apps.benchmark import parse_policies
from activeslam.apps.benchmark.metrics import checkpoints, coverage_at, metric_names, steps_to
from activeslam.apps.benchmark.tables import summary_rows
from activeslam.cli import main
from activeslam.errors import ConfigError

STEPS = 80
SUITE = "procedural:0,maze"


def _args(out, policies):
    return ["benchmark", "--suite", SUITE, "--policies", policies, "--episodes", "2",
            "--steps", str(STEPS), "--out", str(out), "--quiet"]  # fmt: skip


@pytest.fixture(scope="module")
def bench(tiny_checkpoints, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    policies = f"frontier,random,tiny={tiny_checkpoints['det']}+{tiny_checkpoints['bayes']}"
    assert main(_args(out, policies)) == 0
    return out, policies


def _read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_files_and_one_row_per_policy_network_episode(bench):
    out, _ = bench
    for name in ("episodes.csv", "summary.csv", "summary.md", "coverage.png",
                 "maps/frontier.png", "maps/random.png", "maps/tiny.png"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    rows = _read(out / "episodes.csv")
    keys = {(r["policy"], r["network_index"], r["episode"]) for r in rows}
    assert len(rows) == len(keys) == 2 + 2 + 2 * 2
    assert len(list((out / "episodes").rglob("ep*.json"))) == 8


def test_every_policy_runs_the_same_episodes(bench):
    out, _ = bench
    rows = _read(out / "episodes.csv")
    for ep in ("0", "1"):
        same = {(r["world"], r["spawn_seed"], r["start_x"], r["start_y"], r["start_yaw"])
                for r in rows if r["episode"] == ep}  # fmt: skip
        assert len(same) == 1, same
    assert {r["world"] for r in rows} == {"procedural:0", "maze"}


def test_metrics_are_in_range(bench):
    out, _ = bench
    for r in _read(out / "episodes.csv"):
        cov = [float(r[f"coverage_{k}"]) for k in checkpoints(STEPS)]
        assert all(0.0 < c <= 1.0 for c in cov)  # not monotone: a free cell may turn occupied
        assert r["steps_to_90"] == "" or 0 <= float(r["steps_to_90"]) <= STEPS
        assert float(r["reached_90"]) == float(r["steps_to_90"] != "")
        assert 0.0 <= float(r["path_length"]) < 0.3 * STEPS  # 0.26 m/s at most, dt 0.2 s
        assert float(r["collisions"]) >= 0 and float(r["loop_closures"]) >= 0
        assert 0.0 <= float(r["ate"]) < 0.5 and float(r["d_opt_final"]) > 0
        assert int(r["steps_run"]) <= STEPS


def test_summary_has_quartiles_and_a_t_interval_across_networks(bench):
    out, _ = bench
    rows = _read(out / "summary.csv")
    assert len(rows) == 3 * len(metric_names(STEPS))
    for r in rows:
        if r["median"] not in ("", "inf"):
            assert float(r["q25"]) <= float(r["median"]) <= float(r["q75"])
        cov = r["metric"].startswith("coverage_")
        if r["policy"] == "tiny" and cov:
            assert r["networks"] == "2" and r["runs"] == "4"
            assert float(r["net_ci_lo"]) <= float(r["net_mean"]) <= float(r["net_ci_hi"])
        elif r["policy"] != "tiny":
            assert r["net_mean"] == ""  # one network: no interval across networks
    md = (out / "summary.md").read_text()
    assert "| frontier | 1 | 2 |" in md and "Mean over networks" in md


def test_a_rerun_skips_finished_episodes(bench, capsys):
    out, policies = bench
    records = sorted((out / "episodes").rglob("ep*.json"))
    stamps = [p.stat().st_mtime_ns for p in records]
    capsys.readouterr()
    assert main(_args(out, policies)) == 0
    assert "0 of 8 runs now" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in records] == stamps
    # a lost record (or map picture) runs again, alone
    (out / "episodes" / "random" / "net0" / "ep1.json").unlink()
    (out / "maps" / "frontier.png").unlink()
    assert main(_args(out, policies)) == 0
    assert "2 of 8 runs now" in capsys.readouterr().out
    assert (out / "maps" / "frontier.png").is_file()


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--policies", "frontier,frontierr", "'frontierr' is neither a baseline"),
        ("--policies", "a+b", "name a group of networks"),
        ("--suite", "maze,mazz", "unknown item 'mazz'"),
        ("--suite", "procedural:9-1", "ends before it starts"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, flag, value, message):
    argv = _args(tmp_path / "out", "frontier")
    argv[argv.index(flag) + 1] = value
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and err.startswith("activeslam: error:"), err
    assert not (tmp_path / "out").exists()  # checked before --out is made


def test_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["benchmark", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "--suite" in text and "NAME=NET+NET" in text and "--quiet" in text


def test_policy_syntax(tiny_checkpoints):
    det = tiny_checkpoints["det"]
    a, b, c = parse_policies(f"forward,{det}/,grp={det}+builtin:det")
    assert (a.name, a.learned, a.units) == ("forward", False, ("",))
    assert b.name == det and b.learned and b.slug != b.name
    assert c.name == "grp" and c.labels == (det, "builtin:det") and len(c.networks) == 2
    for bad, match in [("frontier,frontier", "twice"), ("a b=builtin:det", "NAME must be"),
                       ("random=builtin:det", "baseline's"), ("x=builtin:det+", "empty network"),
                       ("builtin:nothing", "no .*meta.json")]:  # fmt: skip
        with pytest.raises(ConfigError, match=match):
            parse_policies(bad)


def test_curve_readings():
    curve = [(0, 0.2), (10, 0.5), (20, 0.95), (25, 0.97)]
    assert coverage_at(curve, 5) == pytest.approx(0.35)
    assert coverage_at(curve, 100) == 0.97  # a run that stopped keeps its coverage
    assert steps_to(curve) == 20 and math.isnan(steps_to(curve[:2]))
    assert checkpoints(1500) == (500, 1000, 1500) and checkpoints(2000)[-1] == 2000
    assert checkpoints(90) == (30, 60, 90)


def test_censored_steps_to_90_and_network_means():
    rows = [{"policy": "p", "network_index": j, "steps_to_90": v, **dict.fromkeys(
        metric_names(100), 0.0) | {"steps_to_90": v}} for j, v in
        [(0, 40.0), (0, math.nan), (1, 60.0), (1, 50.0)]]  # fmt: skip
    by = {r["metric"]: r for r in summary_rows(rows, ["p"], 100)}
    s = by["steps_to_90"]
    assert s["median"] == 55.0 and s["q75"] == math.inf  # the unreached run is the latest
    assert math.isnan(s["net_mean"])  # network 0 has no mean
    assert by["path_length"]["net_mean"] == 0.0 and by["path_length"]["networks"] == 2


def test_records_hold_the_exploration_result(bench):
    out, _ = bench
    rec = json.loads((out / "episodes" / "tiny" / "net1" / "ep0.json").read_text())
    assert rec["key"]["steps"] == STEPS and rec["key"]["world"] == "procedural:0"
    assert rec["exploration"]["agent"] == "tiny" and rec["curve"][-1][0] == rec["steps_run"]
