"""A search spec (YAML): which objectives to tune, over which space, with which budget.

Every key is checked and an error names the file and field (:mod:`activeslam.config`).
The search space maps dotted training-config paths (``a2c.kl_weight``,
``network.rho_init``; :class:`~activeslam.agents.TrainConfig`) to a distribution:
``{choice: [...]}``, ``{uniform: [lo, hi]}``, ``{loguniform: [lo, hi]}`` or
``{randint: [lo, hi]}``. The built-in specs live in ``activeslam/apps/tuning/specs/``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from activeslam.agents.config import OBJECTIVES, TrainConfig
from activeslam.apps.sweep.spec import MODELS, TrainSpec
from activeslam.config import builtin_spec_names, from_dict, read_yaml, spec_file, to_dict
from activeslam.errors import ConfigError

__all__ = ["DISTRIBUTIONS", "SearchEval", "TuneSpec", "builtin_tune_specs", "load_tune_spec"]

SPECS = Path(__file__).resolve().parent / "specs"
DISTRIBUTIONS = ("choice", "uniform", "loguniform", "randint")


@dataclass(frozen=True)
class SearchEval:
    """The greedy evaluation that scores a trial after every ``report_every`` steps."""

    protocol: str = "v2"
    epochs: int = 8
    epoch_steps: int = 1500
    robots: int = 8
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("epochs", "epoch_steps", "robots"):
            if getattr(self, name) < 1:
                raise ConfigError(f"evaluate.{name}: must be >= 1, got {getattr(self, name)}")


@dataclass(frozen=True)
class TuneSpec:
    """Objectives x sampled configurations, each trained and scored in rungs (ASHA)."""

    objectives: tuple[str, ...] = ("thesis", "code")
    """Bayes objectives, one search each (``a2c.objective``)."""
    trials: int = 24
    """Sampled configurations per objective."""
    seed: int = 0
    """Training seed of every trial, and the search's random state."""
    max_steps: int = 100_000
    """Training steps of a trial that is never stopped."""
    report_every: int = 25_000
    """Steps between two greedy evaluations (the scheduler's rungs)."""
    grace_steps: int = 25_000
    """ASHA's grace period: no trial stops before this many steps."""
    reduction_factor: float = 3.0
    """ASHA keeps the best 1 / reduction_factor of the trials at each rung."""
    space: dict[str, Any] = field(default_factory=dict)
    """Dotted training-config path -> ``{DISTRIBUTION: arguments}``."""
    train: TrainSpec = field(default_factory=TrainSpec)
    """World, config file, preset and fixed overrides (``steps`` and ``zoo`` unused)."""
    evaluate: SearchEval = field(default_factory=SearchEval)

    def __post_init__(self) -> None:
        bad = [o for o in self.objectives if o not in OBJECTIVES]
        if bad or not self.objectives:
            raise ConfigError(f"objectives: {bad or '[]'}; valid: {list(OBJECTIVES)}")
        for name in ("trials", "max_steps", "report_every", "grace_steps"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name}: must be >= 1, got {getattr(self, name)}")
        if self.reduction_factor <= 1:
            raise ConfigError(f"reduction_factor: must be > 1, got {self.reduction_factor}")
        for path, dist in self.space.items():
            _check_distribution(path, dist)

    def eval_config(self):
        """The clean greedy :class:`~activeslam.apps.evaluation.EvalConfig` that scores a
        trial (and the forward-only reference): on the actor's mean path alone
        (``variance=False``), which acts exactly as the full pass does at half the cost."""
        from activeslam.apps.evaluation import EvalConfig

        e = self.evaluate
        return EvalConfig(noise="none", epochs=e.epochs, epoch_steps=e.epoch_steps,
                          robots=e.robots, seed=e.seed, protocol=e.protocol,
                          world=self.train.world, variance=False)  # fmt: skip

    @property
    def budgets(self) -> tuple[int, ...]:
        """The step counts at which a trial is evaluated (the last is ``max_steps``)."""
        steps = list(range(self.report_every, self.max_steps, self.report_every))
        return (*steps, self.max_steps)


def _check_distribution(path: str, dist: Any) -> None:
    where = f"space.{path}"
    section, _, key = path.rpartition(".")
    target = TrainConfig()
    for part in filter(None, section.split(".")):
        target = getattr(target, part, None)
    if target is None or not dataclasses.is_dataclass(target) or key not in to_dict(target):
        raise ConfigError(f"{where}: not a training-config field (e.g. a2c.kl_weight)")
    if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
        raise ConfigError(f"{where}: expected one of {{{', '.join(DISTRIBUTIONS)}: ...}}")
    kind, args = next(iter(dist.items()))
    if not isinstance(args, list) or not args:
        raise ConfigError(f"{where}.{kind}: expected a list")
    if kind != "choice" and (len(args) != 2 or not all(isinstance(a, int | float) for a in args)
                             or not args[0] < args[1]):  # fmt: skip
        raise ConfigError(f"{where}.{kind}: expected [low, high] with low < high")
    if kind == "loguniform" and args[0] <= 0:
        raise ConfigError(f"{where}.loguniform: the bounds must be > 0")


def builtin_tune_specs() -> list[str]:
    return builtin_spec_names(SPECS)


def load_tune_spec(spec: str | Path) -> TuneSpec:
    """A search spec from a YAML file or a built-in name (``train.config`` made absolute)."""
    path = spec_file(spec, SPECS)
    parsed = from_dict(TuneSpec, read_yaml(path), where=str(path))
    config = parsed.train.config
    if config == "shipped":
        config = str(MODELS / "train_config.yaml")
    elif config is not None:
        config = str((path.resolve().parent / config).resolve())
        if not Path(config).is_file():
            raise ConfigError(f"{path}: train.config: no such file {config}")
    return dataclasses.replace(parsed, train=dataclasses.replace(parsed.train, config=config))
