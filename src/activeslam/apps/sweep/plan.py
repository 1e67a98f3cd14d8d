"""What a sweep runs: its networks (trained, reused from the zoo, named, baselines) and
each network's evaluation runs, with the directories they write.

Layout of a sweep directory ``OUT``::

    train/<method>/seed<k>/                 a network trained by the sweep (activeslam train)
    runs/<network>/<group>/levels/          finished levels, shared by the group's noises
    runs/<network>/<group>/<noise>/         one activeslam evaluate run (metrics.json, ...)

where ``<group>`` is ``<protocol>_<world>_<mode>_s<eval seed>``.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from itertools import product
from pathlib import Path

from activeslam.agents.config import TrainConfig, training_config
from activeslam.agents.trainer import same_run
from activeslam.apps.evaluation import EvalConfig
from activeslam.apps.sweep.spec import MODELS, SweepSpec, TrainSpec
from activeslam.config import replace_from_dict

__all__ = ["EvalRun", "Network", "plan_networks", "plan_runs", "train_config"]

ZOO = MODELS / "zoo"


@dataclass(frozen=True)
class Network:
    """One network of the sweep (or a baseline), the unit of the across-network tables."""

    name: str
    """Directory and table name: ``det-seed0``, a named network's name, or a baseline's."""
    method: str
    """Its group in the across-network statistics (``det``, ``bayes``, a name, a baseline)."""
    seed: int | None
    """Training seed (None: a named checkpoint or a baseline)."""
    checkpoint: str
    """Checkpoint dir (for one the sweep trains: where it will be), or the baseline's name."""
    train: TrainConfig | None = None
    """The config to train it with; None: nothing to train."""
    baseline: bool = False


@dataclass(frozen=True)
class EvalRun:
    """One ``evaluate`` call: a network under one noise, protocol, world, mode and seed."""

    group: str
    noise: str
    config: EvalConfig

    def directory(self, out: Path, network: Network) -> Path:
        return out / "runs" / network.name / self.group / self.noise

    def levels_dir(self, out: Path, network: Network) -> Path:
        return out / "runs" / network.name / self.group / "levels"


def train_config(t: TrainSpec, method: str, seed: int, steps: int | None = None,
                 extra: dict | None = None) -> TrainConfig:  # fmt: skip
    """The training config of one network: ``t``'s preset, file and overrides, then
    ``extra`` (nested keys), one thread, no progress bar or TensorBoard."""
    cfg = training_config(t.preset, t.config, agent=method, world=t.world,
                          steps=t.steps if steps is None else steps, seed=seed)  # fmt: skip
    cfg = replace_from_dict(cfg, t.overrides, where="train.overrides")
    cfg = replace_from_dict(cfg, extra or {}, where="trial")
    return replace_from_dict(cfg, {"progress": False, "tensorboard": False, "threads": 1})


def _zoo_match(cfg: TrainConfig, method: str) -> Path | None:
    """The zoo's ``method`` network trained with ``cfg`` for exactly ``cfg.steps``, if
    there is one."""
    d = ZOO / method / f"seed{cfg.seed}"
    try:
        meta = json.loads((d / "meta.json").read_text())
    except (OSError, ValueError):
        return None
    if meta.get("step") != cfg.steps or not same_run(meta.get("config", {}), cfg):
        return None
    return d


def plan_networks(spec: SweepSpec, out: Path) -> list[Network]:
    """Every network of ``spec``: trained methods x seeds, named networks, baselines."""
    nets = []
    for method in spec.methods:
        variant = spec.variant(method)
        for seed in spec.seeds:
            cfg = train_config(spec.train, variant.agent, seed, extra=variant.overrides)
            zoo = _zoo_match(cfg, method) if spec.train.zoo else None
            if zoo is not None:
                nets.append(Network(f"{method}-seed{seed}", method, seed, str(zoo)))
            else:
                ck = out / "train" / method / f"seed{seed}" / "checkpoint"
                nets.append(Network(f"{method}-seed{seed}", method, seed, str(ck), train=cfg))
    nets += [Network(name, name, None, path) for name, path in spec.networks.items()]
    nets += [Network(b, b, None, b, baseline=True) for b in spec.evaluate.baselines]
    return nets


def _world_tag(world: str) -> str:
    tag = Path(world).stem if world.endswith((".yaml", ".yml", ".world", ".sdf")) else world
    return re.sub(r"[^A-Za-z0-9.-]+", "-", tag)


def plan_runs(spec: SweepSpec, network: Network) -> list[EvalRun]:
    """The evaluation runs of ``network``: every protocol x world x mode x evaluation seed,
    and in each, one run per noise (a baseline: the clean level only; ``override``: Bayes
    networks only, with the threshold calibrated on the clean level)."""
    e = spec.evaluate
    worlds = e.worlds or (spec.train.world,)
    modes = ("greedy",) if network.baseline else e.modes
    if not _is_bayes(network):
        modes = tuple(m for m in modes if m != "override")
    noises = ("none",) if network.baseline else tuple(e.noises)
    runs = []
    for protocol, world, mode, seed in product(e.protocols, worlds, modes, e.seeds):
        group = f"{protocol}_{_world_tag(world)}_{mode}_s{seed}"
        extra = {"threshold": None} if mode == "override" else {}
        if mode == "risk-averse":
            extra["risk"] = e.risk
        for noise in noises:
            levels = None if noise == "none" else e.levels_of(noise)
            cfg = EvalConfig(noise=noise, levels=levels, epochs=e.epochs,
                             epoch_steps=e.epoch_steps, robots=e.robots, seed=seed, mode=mode,
                             world=world, protocol=protocol, **extra)  # fmt: skip
            runs.append(EvalRun(group, noise, cfg))
    return runs


def _is_bayes(network: Network) -> bool:
    if network.baseline:
        return False
    if network.train is not None:
        return network.train.agent == "bayes"
    meta = json.loads((Path(network.checkpoint) / "meta.json").read_text())
    return meta.get("agent") == "bayes"
