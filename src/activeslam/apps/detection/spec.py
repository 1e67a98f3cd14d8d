"""A detection spec (YAML): networks, methods, shifts and levels, novel places.

Every key is checked and an error names the file and the field. Checkpoint paths are
relative to the spec file, or ``builtin:NAME`` under the package's ``models/`` (for example
``builtin:zoo/det/seed0``). Built-in specs (``activeslam detect NAME``) live in
``activeslam/apps/detection/specs/``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from activeslam.apps.detection.methods import METHODS
from activeslam.apps.detection.shifts import FAMILIES, Shift
from activeslam.apps.sweep.spec import resolve_checkpoint
from activeslam.config import builtin_spec_names, from_dict, read_yaml, spec_file
from activeslam.errors import ConfigError

__all__ = ["DetectionSpec", "NovelSpec", "load_detection_spec", "builtin_detection_specs"]

SPECS = Path(__file__).resolve().parent / "specs"


@dataclass(frozen=True)
class NovelSpec:
    """Novel places: worlds the networks never trained on (any WORLD the loader takes)."""

    worlds: tuple[str, ...] = ("house", "maze", "procedural:100000", "procedural:100001")
    epochs: int = 4
    """Robot-epochs per world."""


@dataclass(frozen=True)
class DetectionSpec:
    """What the detection study measures (see :mod:`activeslam.apps.detection`)."""

    networks: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Method family (``det``, ``bayes``) -> checkpoint dirs (one network each)."""
    methods: tuple[str, ...] = tuple(METHODS)
    world: str = "circuit2"
    """The training world: clean frames and the base of every shift come from here."""
    epochs: int = 16
    """Protocol-v2 robot-epochs per network (one spawn each: the bootstrap's unit)."""
    epoch_steps: int = 200
    stride: int = 4
    """Keep every stride-th frame; kept frames alternate between clean negatives and the
    frames that are shifted."""
    seed: int = 0
    shifts: dict[str, tuple[float, ...]] = field(default_factory=dict)
    """Shift kind (``gaussian``, ..., ``stealth``, ``transfer_pgd``) -> levels."""
    stealth_signals: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Family -> the signals stealth PGD pushes down; empty: those of its methods."""
    novel: NovelSpec = field(default_factory=NovelSpec)
    bootstrap: int = 500

    def __post_init__(self) -> None:
        unknown = sorted(set(self.methods) - set(METHODS))
        if unknown:
            raise ConfigError(f"methods: unknown {unknown}; valid: {list(METHODS)}")
        kinds = {k for v in FAMILIES.values() for k in v} - {"novel"}
        bad = sorted(set(self.shifts) - kinds)
        if bad:
            raise ConfigError(f"shifts: unknown {bad}; valid: {sorted(kinds)}")
        for family in {METHODS[m].family for m in self.methods}:
            if not self.networks.get(family):
                raise ConfigError(f"networks.{family}: methods {list(self.methods)} need networks")
        for name in ("epochs", "epoch_steps", "stride", "bootstrap"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name}: must be >= 1, got {getattr(self, name)}")

    def cases(self, family: str) -> list[Shift]:
        """The shifts every network of ``family`` is measured under, novel places last."""
        out = []
        for kind, levels in self.shifts.items():
            if kind.startswith("transfer_") and len(self.networks) < 2:
                continue
            signals = self.family_stealth(family) if kind == "stealth" else (None,)
            out += [Shift(kind, float(lv), signal=s) for s in signals for lv in levels]
        return out + [Shift("novel", world=w) for w in self.novel.worlds]

    def family_stealth(self, family: str) -> tuple[str, ...]:
        if family in self.stealth_signals:
            return tuple(self.stealth_signals[family])
        sig = [s for m in self.methods if METHODS[m].family == family for s in METHODS[m].stealth]
        return tuple(dict.fromkeys([*sig, "sigma_hat"]))


def builtin_detection_specs() -> list[str]:
    return builtin_spec_names(SPECS)


def load_detection_spec(spec: str | Path) -> DetectionSpec:
    """A spec from a YAML file or a built-in name, with its checkpoint paths made absolute."""
    path = spec_file(spec, SPECS)
    try:
        parsed = from_dict(DetectionSpec, read_yaml(path), where=str(path))
    except ConfigError as exc:
        raise ConfigError(str(exc) if str(path) in str(exc) else f"{path}: {exc}") from None
    base = path.resolve().parent
    networks = {
        fam: tuple(
            resolve_checkpoint(p, base, f"{path}: networks.{fam}[{i}]") for i, p in enumerate(ps)
        )
        for fam, ps in parsed.networks.items()
    }
    return dataclasses.replace(parsed, networks=networks)
