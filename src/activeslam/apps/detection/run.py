"""``activeslam detect``: run (or resume) a detection study into a directory.

For each *driver* (one network of a family, or the family's ensemble) the study

1. drives protocol-v2 epochs on the training world with the greedy policy and keeps its
   frames (:mod:`~activeslam.apps.detection.frames`), and the same in each novel place;
2. applies every shift to the base half of the frames, an attack through the driver's
   own model (or, for ``transfer_*``, the other family's network of the same index);
3. scores the clean held-out half, each shifted set and each novel place with every
   method standing on that driver (:mod:`~activeslam.apps.detection.methods`).

Everything lands under ``OUT/frames`` and ``OUT/scores/<method>/<driver>/<case>.npz``; a
rerun skips what exists. The tables (:mod:`~activeslam.apps.detection.tables`) read the
scores only.
"""

from __future__ import annotations

import dataclasses
import json
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from activeslam.apps.detection.frames import DETECT_SALT, FrameSet, collect_frames
from activeslam.apps.detection.methods import METHODS, Method, method_policy
from activeslam.apps.detection.scoring import score_frames
from activeslam.apps.detection.shifts import Shift, apply_shift
from activeslam.apps.detection.spec import DetectionSpec
from activeslam.errors import ConfigError
from activeslam.seeding import derive_seed

__all__ = ["Driver", "drivers", "run_drivers", "NOVEL_EPOCH0"]

NOVEL_EPOCH0 = 1000
"""Epoch ids of novel places start here (world w: NOVEL_EPOCH0 + 100 w)."""


@dataclass(frozen=True)
class Driver:
    """One network of a family (``index``), or the family's pooled ensemble (None)."""

    family: str
    index: int | None

    @property
    def name(self) -> str:
        return f"{self.family}-ensemble" if self.index is None else f"{self.family}-{self.index}"


def drivers(spec: DetectionSpec) -> list[Driver]:
    """The drivers the spec's methods stand on, networks first, then ensembles."""
    out = []
    for family in dict.fromkeys(METHODS[m].family for m in spec.methods):
        if any(not METHODS[m].pooled and METHODS[m].family == family for m in spec.methods):
            out += [Driver(family, k) for k in range(len(spec.networks[family]))]
    pooled = {METHODS[m].family for m in spec.methods if METHODS[m].pooled}
    return out + [Driver(f, None) for f in pooled]


def _methods(spec: DetectionSpec, driver: Driver) -> list[Method]:
    return [METHODS[m] for m in spec.methods
            if METHODS[m].family == driver.family and METHODS[m].pooled == (driver.index is None)]  # fmt: skip


class _Models:
    """Networks loaded once, in eval mode."""

    def __init__(self, spec: DetectionSpec):
        self.spec, self._cache = spec, {}

    def actor(self, family: str, k: int):
        from activeslam.agents.trainer import load_actor

        if (family, k) not in self._cache:
            self._cache[family, k] = load_actor(self.spec.networks[family][k]).eval()
        return self._cache[family, k]

    def actors(self, driver: Driver) -> list:
        if driver.index is not None:
            return [self.actor(driver.family, driver.index)]
        return [self.actor(driver.family, k) for k in range(len(self.spec.networks[driver.family]))]

    def model(self, driver: Driver):
        from activeslam.apps.detection.ensemble_model import EnsembleModel

        actors = self.actors(driver)
        return actors[0] if driver.index is not None else EnsembleModel(actors)

    def transfer(self, driver: Driver):
        """The other family's network of the same index (None if there is none)."""
        if driver.index is None:
            return None
        other = [f for f in self.spec.networks if f != driver.family]
        if not other or driver.index >= len(self.spec.networks[other[0]]):
            return None
        return self.actor(other[0], driver.index)


def _drive_policy(models: _Models, driver: Driver):
    from activeslam.agents import ActorPolicy, EnsemblePolicy

    actors = models.actors(driver)
    return (
        ActorPolicy(actors[0], signals=()) if driver.index is not None else EnsemblePolicy(actors)
    )


def _frames(out: Path, spec: DetectionSpec, driver: Driver, models: _Models, world: str,
            epochs: int, first_epoch: int) -> FrameSet:  # fmt: skip
    key = "".join(c if c.isalnum() else "-" for c in world)
    path = out / "frames" / driver.name / f"{key}.npz"
    if path.is_file():
        return FrameSet.load(path)
    fs = collect_frames(_drive_policy(models, driver), world, epochs=epochs,
                        epoch_steps=spec.epoch_steps, stride=spec.stride, seed=spec.seed,
                        first_epoch=first_epoch)  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    fs.save(path)
    return fs


def _save(path: Path, scores: dict[str, np.ndarray], epoch, snr, case: Shift | None) -> None:
    """Scores, epochs, SNR and the case (JSON) of one scored frame set, written atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.npz")
    meta = json.dumps(None if case is None else dataclasses.asdict(case))
    np.savez(tmp, epoch=epoch, snr_db=snr, case=np.array(meta),
             **{f"signal_{k}": v for k, v in scores.items()})  # fmt: skip
    tmp.replace(path)


def _score_case(out, spec, driver, models, methods, case: Shift | None, frames: FrameSet,
                snr) -> None:  # fmt: skip
    """Score one set of frames with every method of the driver (clean when case is None)."""
    key = "clean" if case is None else case.key
    seed = derive_seed(spec.seed, DETECT_SALT, zlib.crc32(key.encode()))
    for m in methods:
        path = out / "scores" / m.name / driver.name / f"{key}.npz"
        if path.is_file():
            continue
        policy = method_policy(m, models.actors(driver))
        scores = score_frames(policy, frames.frames, m.signals, seed)
        _save(path, scores, frames.epoch, snr, case)


def _case_done(out: Path, driver: Driver, methods, key: str) -> bool:
    return all((out / "scores" / m.name / driver.name / f"{key}.npz").is_file() for m in methods)


def _shifted(out, spec, driver, models, case: Shift, base: FrameSet):
    if case.kind == "novel":
        w = spec.novel.worlds.index(case.world)
        fs = _frames(out, spec, driver, models, case.world, spec.novel.epochs,
                     NOVEL_EPOCH0 + 100 * w)  # fmt: skip
        return fs, np.full(len(fs.epoch), np.nan)
    model = models.transfer(driver) if case.kind.startswith("transfer_") else models.model(driver)
    if model is None:
        return None, None
    seed = derive_seed(spec.seed, DETECT_SALT, zlib.crc32(case.key.encode()))
    x, snr = apply_shift(case, base.frames, model, seed)
    return FrameSet(x, base.epoch, base.step), snr


def run_driver(out: Path, spec: DetectionSpec, driver: Driver, models: _Models, bar) -> None:
    """Frames, shifts and scores of one driver (see module docstring)."""
    methods = _methods(spec, driver)
    clean = _frames(out, spec, driver, models, spec.world, spec.epochs, 0)
    base = clean.half(1)
    negatives = clean.half(0)
    _score_case(out, spec, driver, models, methods, None, negatives,
                np.full(len(negatives.epoch), np.inf))  # fmt: skip
    for case in spec.cases(driver.family):
        bar.set_postfix_str(f"{driver.name} {case.key}")
        if not _case_done(out, driver, methods, case.key):
            frames, snr = _shifted(out, spec, driver, models, case, base)
            if frames is not None:
                _score_case(out, spec, driver, models, methods, case, frames, snr)
        bar.update()


def run_drivers(out: str | Path, spec: DetectionSpec, *, threads: int = 1,
                progress: bool = True, only: Sequence[str] | None = None) -> list[Driver]:  # fmt: skip
    """Run every driver of ``spec`` (or those named in ``only``) into ``out`` (resumable);
    returns the drivers run. Drivers are independent: a study may be split over processes
    or machines with ``only`` and their ``scores/`` directories merged."""
    out = Path(out)
    torch.set_num_threads(threads)
    models = _Models(spec)
    ds = drivers(spec)
    if only is not None:
        unknown = sorted(set(only) - {d.name for d in ds})
        if unknown:
            raise ConfigError(f"--drivers: unknown {unknown}; valid: {[d.name for d in ds]}")
        ds = [d for d in ds if d.name in set(only)]
    (out / "networks.json").write_text(json.dumps(
        {d.name: [spec.networks[d.family][k] for k in
                  ([d.index] if d.index is not None else range(len(spec.networks[d.family])))]
         for d in drivers(spec)}, indent=2) + "\n")  # fmt: skip
    total = sum(len(spec.cases(d.family)) for d in ds)
    with tqdm(total=total, desc="detect", unit="case", disable=not progress) as bar:
        for d in ds:
            run_driver(out, spec, d, models, bar)
    return ds
