"""Sweep specs, plans and the across-network tables (no Ray needed here)."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from activeslam.apps.sweep import builtin_specs, load_spec, plan_networks, plan_runs, plan_sweep
from activeslam.apps.sweep.plan import train_config
from activeslam.apps.sweep.run import interleaved
from activeslam.apps.sweep.tables import difference_rows, mode_rows, summary_rows
from activeslam.errors import ConfigError
from activeslam.report.across_networks import headline_markdown
from activeslam.robustness.networks import method_difference, paired_difference

SPECS = Path(__file__).resolve().parents[2] / "src/activeslam/apps/sweep/specs"


def _spec(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "spec.yaml"
    p.write_text(text)
    return p


def test_builtin_specs_load_and_plan(tmp_path):
    assert {"modes", "study", "thesis", "tiny"} <= set(builtin_specs())
    for name in builtin_specs():
        spec = load_spec(name)
        for net in plan_networks(spec, tmp_path):
            assert plan_runs(spec, net)


def test_study_reuses_the_zoo_networks_trained_with_the_shipped_config(tmp_path):
    spec = load_spec("study")
    nets = {n.name: n for n in plan_networks(spec, tmp_path)}
    assert spec.seeds == (0, 1, 2, 3, 4)
    zoo = Path(__file__).resolve().parents[2] / "src/activeslam/models/zoo"
    for method in ("det", "bayes"):
        for seed in (0, 1):  # committed to the zoo before this test was written
            net = nets[f"{method}-seed{seed}"]
            assert net.train is None, f"{net.name} would be retrained: its config differs"
            assert Path(net.checkpoint) == zoo / method / f"seed{seed}"
    assert nets["det-original"].method == "det-original"
    tuned = yaml.safe_load((SPECS / "tuned/thesis.yaml").read_text())["overrides"]
    assert nets["bayes-thesis-seed0"].method == "bayes-thesis"
    variant = spec.variant("bayes-thesis")  # the thesis objective's tuned config
    thesis = train_config(spec.train, variant.agent, 0, extra=variant.overrides)
    assert thesis.agent == "bayes" and thesis.steps == 300000
    assert thesis.a2c.objective == "thesis" and thesis.a2c.nll_weight == tuned["a2c"]["nll_weight"]
    assert thesis.network.rho_init == tuned["network"]["rho_init"]
    code = yaml.safe_load((SPECS / "tuned/code.yaml").read_text())["overrides"]
    variant = spec.variant("bayes-code")  # the code objective's tuned config
    cfg = train_config(spec.train, variant.agent, 0, extra=variant.overrides)
    assert cfg.a2c.objective == "code" and cfg.a2c.adam_lr == code["a2c"]["adam_lr"]
    for seed in spec.seeds:  # the study trained and exported all five
        assert Path(nets[f"bayes-code-seed{seed}"].checkpoint) == zoo / "bayes-code" / f"seed{seed}"
    inside = yaml.safe_load((SPECS / "tuned/thesis-inside.yaml").read_text())["overrides"]
    variant = spec.variant("bayes-thesis-inside")  # the KL inside the advantage weighting
    cfg = train_config(spec.train, variant.agent, 0, extra=variant.overrides)
    assert cfg.a2c.objective == "thesis-inside" and cfg.steps == 300000
    assert cfg.a2c.nll_weight == inside["a2c"]["nll_weight"]


def test_the_modes_sweep_trains_nothing_the_zoo_holds(tmp_path):
    nets = plan_networks(load_spec("modes"), tmp_path)
    assert {n.method for n in nets} == {
        "bayes",
        "bayes-thesis",
        "bayes-code",
        "bayes-thesis-inside",
    }
    assert [n.name for n in nets if n.train is not None] == []


def test_trials_go_round_robin_over_methods(tmp_path):
    plan = interleaved(plan_sweep(load_spec("study"), tmp_path))
    names = [net.name for net, _ in plan]
    assert names[:8] == [
        "det-seed0",
        "bayes-seed0",
        "bayes-thesis-seed0",
        "bayes-code-seed0",
        "bayes-thesis-inside-seed0",
        "det-original",
        "bayes-original",
        "det-seed1",
    ]  # each named network is its own group
    assert sorted(names) == sorted(n.name for n in plan_networks(load_spec("study"), tmp_path))


def test_a_network_outside_the_zoo_is_trained_into_the_sweep(tmp_path):
    spec = load_spec(_spec(tmp_path, "methods: [det]\nseeds: [7]\ntrain: {steps: 1000}\n"))
    (net,) = plan_networks(spec, tmp_path / "out")
    assert net.train is not None and net.train.steps == 1000 and net.train.seed == 7
    assert net.train.threads == 1 and not net.train.progress
    assert net.checkpoint == str(tmp_path / "out/train/det/seed7/checkpoint")


def test_a_variant_method_trains_its_agent_with_its_overrides(tmp_path):
    """A tuned objective as a method: inline keys, or a tune best.yaml's ``overrides``."""
    best = {"objective": "code", "overrides": {"a2c": {"objective": "code", "nll_weight": 0.3}}}
    (tmp_path / "best.yaml").write_text(yaml.safe_dump(best))
    spec = load_spec(_spec(tmp_path, """
methods: [det, bayes-thesis, bayes-code]
seeds: [0]
variants:
  bayes-thesis: {agent: bayes, overrides: {a2c: {objective: thesis, kl_weight: 1.0e-3}}}
  bayes-code: {overrides: best.yaml}
"""))  # fmt: skip
    nets = {n.name: n for n in plan_networks(spec, tmp_path / "out")}
    thesis, code = nets["bayes-thesis-seed0"], nets["bayes-code-seed0"]
    assert thesis.method == "bayes-thesis" and thesis.train.agent == "bayes"
    assert thesis.train.a2c.objective == "thesis" and thesis.train.a2c.kl_weight == 1e-3
    assert code.train.a2c.objective == "code" and code.train.a2c.nll_weight == 0.3
    assert code.checkpoint == str(tmp_path / "out/train/bayes-code/seed0/checkpoint")
    assert nets["det-seed0"].train is None  # still the zoo's DET seed 0
    assert spec.method_pairs[0] == ("bayes-thesis", "det")


def test_plan_runs_cover_the_grid_and_share_a_levels_dir_per_group(tmp_path):
    spec = load_spec(_spec(tmp_path, """
methods: [det, bayes]
seeds: 0-1
evaluate:
  protocols: [v2, thesis]
  noises: {gaussian: [0.1, 0.2], fgsm: thesis}
  modes: [greedy, override]
  baselines: [random]
"""))  # fmt: skip
    nets = {n.name: n for n in plan_networks(spec, tmp_path)}
    assert set(nets) == {"det-seed0", "det-seed1", "bayes-seed0", "bayes-seed1", "random"}
    det, bayes = plan_runs(spec, nets["det-seed0"]), plan_runs(spec, nets["bayes-seed0"])
    assert len(det) == 2 * 1 * 2  # protocols x greedy only x noises
    assert len(bayes) == 2 * 2 * 2  # override only for Bayes networks
    assert {r.config.levels for r in det if r.noise == "gaussian"} == {(0.1, 0.2)}
    (base,) = plan_runs(spec, nets["random"])[:1]
    assert base.noise == "none" and len(plan_runs(spec, nets["random"])) == 2
    groups = {(r.group, r.levels_dir(tmp_path, nets["det-seed0"])) for r in det}
    assert len(groups) == 2 and all(d.name == "levels" for _, d in groups)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("methods: [dqn]\n", "methods"),
        ("seeds: 4-2\n", "seeds"),
        ("seeds: [1, 1]\n", "seeds"),
        ("evaluate: {noises: {gaussian: [-1]}}\n", "evaluate.noises.gaussian"),
        ("evaluate: {noises: {laser: thesis}}\n", "evaluate.noises.laser"),
        ("evaluate: {protocols: [v3]}\n", "evaluate.protocols"),
        ("evaluate: {epochs: 0}\n", "evaluate.epochs"),
        ("evaluate: {epoch: 3}\n", "epoch"),
        ("networks: {x: no/such/dir}\n", "networks.x"),
        ("networks: {det: builtin:det}\n", "clash"),
        ("differences: [[det, dqn]]\n", "differences"),
        ("train: {config: missing.yaml}\n", "train.config"),
        ("train: {steps: many}\n", "train.steps"),
        ("variants: {det: {agent: det}}\n", "clash"),
        ("variants: {x: {agent: dqn}}\n", "variants.x.agent"),
        ("variants: {x: {overrides: nope.yaml}}\n", "variants.x.overrides"),
        ("methods: [y]\nvariants: {x: {}}\n", "methods"),
    ],
)
def test_a_bad_spec_names_its_field(tmp_path, text, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        load_spec(_spec(tmp_path, text))


def test_a_missing_spec_lists_the_builtin_ones(tmp_path):
    with pytest.raises(ConfigError, match="built-in specs"):
        load_spec(tmp_path / "nope.yaml")


# ---- tables ---------------------------------------------------------------------------


def _rows(rng, methods: dict[str, float], networks: int, epochs: int) -> tuple[list, dict]:
    """Synthetic networks.csv rows (clean and one level) and each row's epoch returns."""
    rows, returns = [], {}
    for method, shift in methods.items():
        for k in range(networks):
            offset = rng.normal(0, 50)
            for noise, level, drop in (("none", 0.0, 0.0), ("gaussian", 0.5, 300.0 + shift)):
                x = rng.normal(2000 + offset - drop, 40, size=epochs)
                m, (lo, hi) = x.mean(), stats.t.interval(0.95, epochs - 1, x.mean(), stats.sem(x))
                row = {"method": method, "seed": k, "network": f"{method}-seed{k}",
                       "protocol": "v2", "world": "circuit2", "mode": "greedy",
                       "eval_seed": 0, "noise": noise, "level": level,
                       "label": "clean" if noise == "none" else f"{noise}:{level:g}",
                       "epochs": epochs, "return_mean": m, "return_ci_lo": lo,
                       "return_ci_hi": hi, "return_std": x.std(ddof=1),
                       "collisions_mean": 1.0, "coverage_mean": 0.5,
                       "variance_mean": None if method == "det" else 0.01, "snr_db": None}  # fmt: skip
                rows.append(row)
                returns[(row["network"], noise)] = x
    return rows, returns


def test_summary_is_across_networks_with_the_pooled_epoch_interval_secondary():
    rows, returns = _rows(np.random.default_rng(0), {"det": 0.0, "bayes": -100.0}, 5, 16)
    summary = summary_rows(rows)
    assert len(summary) == 4
    for s in summary:
        nets = [f"{s['method']}-seed{k}" for k in range(5)]
        means = [returns[(n, s["noise"])].mean() for n in nets]
        lo, hi = stats.t.interval(0.95, 4, np.mean(means), stats.sem(means))
        assert s["networks"] == 5 and s["epochs"] == 80
        assert s["return_mean"] == pytest.approx(np.mean(means))
        assert (s["return_ci_lo"], s["return_ci_hi"]) == pytest.approx((lo, hi))
        assert s["return_boot_lo"] < s["return_mean"] < s["return_boot_hi"]
        pooled = np.concatenate([returns[(n, s["noise"])] for n in nets])
        plo, phi = stats.t.interval(0.95, pooled.size - 1, pooled.mean(), stats.sem(pooled))
        assert (s["epoch_ci_lo"], s["epoch_ci_hi"]) == pytest.approx((plo, phi))
        clean = [returns[(n, "none")].mean() for n in nets]
        assert s["retention_mean"] == pytest.approx(np.mean(np.divide(means, clean)))
        det = s["method"] == "det"
        assert math.isnan(s["variance_mean"]) if det else s["variance_mean"] == 0.01


def test_differences_test_method_a_minus_b_over_networks():
    rows, returns = _rows(np.random.default_rng(1), {"det": 0.0, "bayes": -100.0}, 5, 16)
    (clean, level) = difference_rows(rows, [("bayes", "det")])
    a = [returns[(f"bayes-seed{k}", "gaussian")].mean() for k in range(5)]
    b = [returns[(f"det-seed{k}", "gaussian")].mean() for k in range(5)]
    ref = method_difference(a, b)
    assert level["noise"] == "gaussian" and clean["noise"] == "none"
    assert level["return_diff"] == pytest.approx(ref.difference)
    assert (level["return_ci_lo"], level["return_ci_hi"]) == pytest.approx(ref.ci95)
    assert level["p_permutation"] == pytest.approx(ref.p_permutation)
    assert level["return_diff"] > 0  # Bayes loses 100 less at the level, by construction
    assert math.isnan(clean["retention_diff"])  # both retentions are 1 by definition


def test_mode_rows_pair_each_mode_with_greedy_acting_on_the_same_networks():
    rows, returns = _rows(np.random.default_rng(3), {"bayes": 0.0}, 5, 8)
    risky = [{**r, "mode": "risk-averse", "return_mean": r["return_mean"] + 10.0 * r["seed"],
              "collisions_mean": 0.5} for r in rows]  # fmt: skip
    out = mode_rows(rows + risky)
    assert [(r["mode"], r["noise"]) for r in out] == [("risk-averse", "none"),
                                                       ("risk-averse", "gaussian")]  # fmt: skip
    for r in out:
        ref = paired_difference([10.0 * k for k in range(5)], [0.0] * 5)
        assert r["method"] == "bayes" and r["return_networks"] == 5
        assert r["return_diff"] == pytest.approx(20.0)
        assert (r["return_ci_lo"], r["return_ci_hi"]) == pytest.approx(ref.ci95)
        assert r["collisions_diff"] == -0.5 and r["collisions_greedy"] == 1.0
        assert r["coverage_diff"] == 0.0
    assert mode_rows(rows) == []  # greedy alone: nothing to compare


def test_headline_table_labels_its_intervals_and_gives_each_level():
    rows, _ = _rows(np.random.default_rng(2), {"det": 0.0, "bayes": -100.0}, 3, 4)
    md = headline_markdown(summary_rows(rows), difference_rows(rows, [("bayes", "det")]), "t")
    assert "across networks" in md and "epoch CI" in md
    body = [ln for ln in md.splitlines() if ln.startswith("| ")]
    assert body[0].count("|") == 5  # level, det, bayes, bayes - det
    assert [ln.split("|")[1].strip() for ln in body[1:]] == ["clean", "gaussian 0.5"]
    assert "(n=3)" in body[1] and "p=" in body[2]
