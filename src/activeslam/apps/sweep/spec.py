"""A sweep spec (YAML): methods x training seeds x protocols x worlds x noise levels.

A spec names what to train and how to evaluate it; every key is checked and an error names
the file and the field (:mod:`activeslam.config`). Paths inside a spec are relative to the
spec file; ``builtin:det`` and ``builtin:bayes`` name the shipped agents, and ``train.config:
shipped`` the shipped training config. The built-in specs (``activeslam sweep NAME``) live
in ``activeslam/apps/sweep/specs/``.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeslam.agents.config import AGENTS
from activeslam.apps.evaluation.config import EVAL_MODES
from activeslam.apps.evaluation.protocol import PROTOCOLS
from activeslam.config import builtin_spec_names, from_dict, read_yaml, spec_file
from activeslam.errors import ConfigError
from activeslam.policy import BASELINES
from activeslam.robustness.perturbations import DEFAULT_LEVELS, NOISES

__all__ = [
    "EvalSpec",
    "MethodVariant",
    "SweepSpec",
    "TrainSpec",
    "builtin_specs",
    "load_spec",
    "resolve_checkpoint",
]

MODELS = Path(__file__).resolve().parents[2] / "models"
SPECS = Path(__file__).resolve().parent / "specs"
_RANGE = re.compile(r"^\s*(\d+)\s*(?:-\s*(\d+)\s*)?$")


@dataclass(frozen=True)
class TrainSpec:
    """How every (method, seed) network is trained (``activeslam train``'s options)."""

    steps: int = 300_000
    """Env steps per network."""
    world: str = "circuit2"
    """Training world."""
    config: str | None = "shipped"
    """Training config file (relative to the spec), ``shipped`` (the shipped agents'
    ``models/train_config.yaml``) or null (the preset alone)."""
    preset: str = "thesis"
    """``thesis`` or ``thesis-text`` (docs/agents.md), under the config file's keys."""
    overrides: dict = field(default_factory=dict)
    """Further training-config keys, applied last (for example ``{epoch_steps: 200}``)."""
    zoo: bool = True
    """Reuse a network of the package's zoo (``models/zoo/<method>/seed<k>``) when it was
    trained with exactly this config and budget, instead of training it again."""


@dataclass(frozen=True)
class EvalSpec:
    """How every network is evaluated (``activeslam evaluate``'s options)."""

    protocols: tuple[str, ...] = ("v2",)
    """``v2`` and/or ``thesis`` (:mod:`activeslam.apps.evaluation.protocol`)."""
    worlds: tuple[str, ...] = ()
    """Evaluation worlds; empty: the training world."""
    noises: dict[str, Any] = field(default_factory=lambda: {"gaussian": "thesis", "fgsm": "thesis"})
    """Noise kind -> its levels (a list of sigma / eps) or ``thesis`` (the thesis's list).
    The clean level is always run too."""
    modes: tuple[str, ...] = ("greedy",)
    """Acting modes (:data:`~activeslam.apps.evaluation.config.EVAL_MODES`); ``override``
    runs on Bayes networks only, with the threshold calibrated on the clean level."""
    risk: float = 1.0
    """``risk-averse`` mode's k."""
    seeds: tuple[int, ...] = (0,)
    """Evaluation seeds (each a full set of epochs)."""
    epochs: int = 16
    """Robot-epochs per level, network and evaluation seed."""
    epoch_steps: int = 1500
    """Steps per robot-epoch."""
    robots: int = 16
    """Robot-epochs run side by side in one vector env."""
    baselines: tuple[str, ...] = ()
    """Baselines evaluated clean (``random``, ``forward``, ``frontier``)."""

    def __post_init__(self) -> None:
        _subset("evaluate.protocols", self.protocols, PROTOCOLS)
        _subset("evaluate.modes", self.modes, EVAL_MODES)
        _subset("evaluate.baselines", self.baselines, tuple(BASELINES))
        for name in ("epochs", "epoch_steps", "robots"):
            if getattr(self, name) < 1:
                raise ConfigError(f"evaluate.{name}: must be >= 1, got {getattr(self, name)}")
        for noise in self.noises:
            self.levels_of(noise)  # checks the noise and its levels

    def levels_of(self, noise: str) -> tuple[float, ...]:
        """The levels of ``noise`` (``thesis``: the thesis's list)."""
        where = f"evaluate.noises.{noise}"
        if noise not in NOISES or noise == "none":
            valid = [n for n in NOISES if n != "none"]
            raise ConfigError(f"{where}: unknown noise; valid: {valid}")
        levels = self.noises[noise]
        if levels == "thesis":
            return tuple(DEFAULT_LEVELS[noise])
        ok = isinstance(levels, list | tuple) and levels
        if not ok or any(isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0
                         for v in levels):  # fmt: skip
            raise ConfigError(
                f"{where}: expected 'thesis' or a list of numbers >= 0, got {levels!r}"
            )
        return tuple(float(v) for v in levels)


@dataclass(frozen=True)
class MethodVariant:
    """A named method beyond ``det`` and ``bayes``: an agent trained with further config
    keys (for example a tuned objective, ``activeslam tune``'s ``best.yaml``)."""

    agent: str = "bayes"
    """``det`` or ``bayes``."""
    overrides: dict | str = field(default_factory=dict)
    """Training-config keys applied after ``train.overrides``: a nested mapping, or a YAML
    file (relative to the spec) holding one, or a ``best.yaml`` (its ``overrides``)."""


@dataclass(frozen=True)
class SweepSpec:
    """Methods x training seeds (trained or reused) plus named checkpoints, each evaluated
    through every protocol, world, mode, evaluation seed and level of ``evaluate``."""

    methods: tuple[str, ...] = ("det", "bayes")
    """Trained methods: ``det``, ``bayes`` or a name of ``variants``."""
    variants: dict[str, MethodVariant] = field(default_factory=dict)
    """Further methods by name (``bayes-thesis``, ...): their agent and config keys."""
    seeds: tuple[int, ...] | str = (0,)
    """Training seeds: a list, or a range such as ``0-4``."""
    networks: dict[str, str] = field(default_factory=dict)
    """Further networks by name -> checkpoint dir (``builtin:det``, ``builtin:bayes`` or a
    path); each is its own group in the tables."""
    differences: tuple[tuple[str, str], ...] | None = None
    """Method pairs ``[a, b]`` whose difference a - b is tested; None: every later method
    against every earlier one in ``methods`` (``bayes - det`` for the default)."""
    train: TrainSpec = field(default_factory=TrainSpec)
    evaluate: EvalSpec = field(default_factory=EvalSpec)

    def __post_init__(self) -> None:
        clash = set(self.variants) & set(AGENTS)
        if clash:
            raise ConfigError(f"variants: names {sorted(clash)} clash with an agent")
        for name, v in self.variants.items():
            _subset(f"variants.{name}.agent", (v.agent,), AGENTS)
        _subset("methods", self.methods, AGENTS + tuple(self.variants))
        object.__setattr__(self, "seeds", _seed_list(self.seeds))
        clash = set(self.networks) & (set(self.methods) | set(self.evaluate.baselines))
        if clash:
            raise ConfigError(f"networks: names {sorted(clash)} clash with a method or baseline")
        for a, b in self.method_pairs:
            _subset("differences", (a, b), self.methods + tuple(self.networks))

    def variant(self, method: str) -> MethodVariant:
        """``method``'s agent and config keys (``det`` and ``bayes``: the agent alone)."""
        return self.variants.get(method) or MethodVariant(agent=method)

    @property
    def method_pairs(self) -> tuple[tuple[str, str], ...]:
        if self.differences is not None:
            return tuple(self.differences)
        m = self.methods
        return tuple((m[j], m[i]) for i in range(len(m)) for j in range(i + 1, len(m)))


def _subset(where: str, values, valid) -> None:
    bad = [v for v in values if v not in valid]
    if bad:
        raise ConfigError(f"{where}: unknown {bad}; valid: {list(valid)}")


def _seed_list(seeds) -> tuple[int, ...]:
    if isinstance(seeds, str):
        m = _RANGE.match(seeds)
        if not m or (m.group(2) and int(m.group(2)) < int(m.group(1))):
            raise ConfigError(f"seeds: {seeds!r} is not a seed or a range such as 0-4")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        return tuple(range(lo, hi + 1))
    if any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ConfigError(f"seeds: expected distinct seeds >= 0, got {list(seeds)}")
    return tuple(seeds)


def builtin_specs() -> list[str]:
    """Names of the specs shipped with the package."""
    return builtin_spec_names(SPECS)


def resolve_checkpoint(path: str, base: Path, where: str) -> str:
    """A spec path: ``builtin:NAME`` (a shipped agent) or relative to the spec file."""
    if path.startswith("builtin:"):
        p = MODELS / path.removeprefix("builtin:")
    else:
        p = (base / path).resolve()
    if not (p / "meta.json").is_file():
        raise ConfigError(f"{where}: {path!r} is not a checkpoint dir (no meta.json at {p})")
    return str(p)


def load_spec(spec: str | Path) -> SweepSpec:
    """A spec from a YAML file or a built-in name, with its paths made absolute."""
    path = spec_file(spec, SPECS)
    parsed = from_dict(SweepSpec, read_yaml(path), where=str(path))
    base = path.resolve().parent
    networks = {name: resolve_checkpoint(p, base, f"{path}: networks.{name}")
                for name, p in parsed.networks.items()}  # fmt: skip
    config = parsed.train.config
    if config == "shipped":
        config = str(MODELS / "train_config.yaml")
    elif config is not None:
        config = str((base / config).resolve())
        if not Path(config).is_file():
            raise ConfigError(f"{path}: train.config: no such file {config}")
    train = dataclasses.replace(parsed.train, config=config)
    variants = {name: _read_overrides(v, base, f"{path}: variants.{name}.overrides")
                for name, v in parsed.variants.items()}  # fmt: skip
    return dataclasses.replace(parsed, networks=networks, train=train, variants=variants)


def _read_overrides(v: MethodVariant, base: Path, where: str) -> MethodVariant:
    """``v`` with a file of overrides read (a ``best.yaml``: its ``overrides``)."""
    if not isinstance(v.overrides, str):
        return v
    f = (base / v.overrides).resolve()
    if not f.is_file():
        raise ConfigError(f"{where}: no such file {f}")
    data = read_yaml(f)
    data = data.get("overrides", data) if isinstance(data, dict) else data
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: {f} holds no mapping of config keys")
    return dataclasses.replace(v, overrides=data)
