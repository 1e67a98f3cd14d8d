"""benchmarks/study_snapshot.py exports the networks a sweep trained to the zoo, where the
sweep of a fresh checkout finds them instead of training them again."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import activeslam.apps.sweep.plan as sweep_plan
from activeslam.agents import train
from activeslam.apps.sweep import load_spec
from activeslam.apps.sweep.plan import plan_networks

SPEC = """
methods: [bayes-x]
seeds: [0]
variants:
  bayes-x: {agent: bayes, overrides: {a2c: {objective: thesis}}}
train:
  steps: 64
  overrides: {epoch_steps: 16, a2c: {n_envs: 2, n_steps: 8}}
"""


def test_a_trained_network_is_exported_once_and_then_reused(
    benchmark_script, tmp_path, monkeypatch
):
    snapshot = benchmark_script("study_snapshot")
    zoo = tmp_path / "zoo"
    monkeypatch.setattr(sys.modules["zoo"], "ZOO", zoo)
    monkeypatch.setattr(sweep_plan, "ZOO", zoo)
    monkeypatch.setattr(snapshot, "ZOO_STEPS", 64)
    (tmp_path / "spec.yaml").write_text(SPEC)
    spec, out = load_spec(tmp_path / "spec.yaml"), tmp_path / "sweep"
    plan = [(net, []) for net in plan_networks(spec, out)]
    ((net, _),) = plan
    assert net.train is not None
    assert snapshot.export_trained(plan, "spec", out) == []  # not trained yet
    train(net.train, Path(net.checkpoint).parent)
    (zoo / "bayes-x/seed0").mkdir(parents=True)  # a killed export's leftovers: replaced
    monkeypatch.setattr(snapshot, "ZOO_STEPS", 300_000)
    assert snapshot.export_trained(plan, "spec", out) == []  # not the zoo's budget
    monkeypatch.setattr(snapshot, "ZOO_STEPS", 64)

    assert snapshot.export_trained(plan, "spec", out) == ["bayes-x-seed0"]
    assert snapshot.export_trained(plan, "spec", out) == []  # once
    meta = json.loads((zoo / "bayes-x/seed0/meta.json").read_text())
    assert meta["step"] == 64 and meta["config"]["a2c"]["objective"] == "thesis"
    assert meta["provenance"]["command"].startswith("activeslam sweep spec --out ")
    assert (zoo / "bayes-x/seed0/epochs.csv").is_file()
    assert not (zoo / "bayes-x/seed0.part").exists()
    (reused,) = plan_networks(spec, tmp_path / "fresh")
    assert reused.train is None and Path(reused.checkpoint) == zoo / "bayes-x/seed0"
