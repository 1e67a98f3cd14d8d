"""Finished evaluation levels on disk, so a killed sweep resumes where it stopped.

A thesis-scale sweep is hours of compute (200 epochs of 1500 steps per level).
:func:`~activeslam.apps.evaluation.evaluate` with an output directory stores every level
as soon as it finishes, in ``OUT/levels/<label>.json`` (records, timing, the key)
and ``OUT/levels/<label>.npz`` (frame variances, epochs, trajectory arrays). A rerun
with the same arguments loads each stored level instead of running it again.

A stored level is reused only if its *key* matches: everything that determines the
level's numbers, i.e. the checkpoint (SHA-256 of ``model.safetensors`` and ``meta.json``) and
the evaluation config without ``levels`` and ``include_clean`` (which only list the
levels) and, for the clean level, without the perturbation's own fields (so sweeps under
two noises may share one clean level through one ``levels`` directory), plus the level itself and the override threshold. ``robots`` and ``threads``
stay in the key: they change a level's numbers only by the float rounding of the batched
network passes, but a resumed sweep should equal an uninterrupted one bit for bit. A level stored under another key is
run again and overwritten. A store removes the old ``.json`` first, then writes the
``.npz`` (with a hash of the key inside) and the ``.json``, each via a temporary file and
a rename, so a kill mid-write leaves no level that looks complete; unreadable files count
as missing. Pickles are never written or loaded.

The key does not cover the code: a level stored by another commit (recorded in the
``.json``) is reused with a warning, so a long sweep can resume after a change that does
not touch its numbers. After one that does, use a fresh ``OUT``.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import warnings
import zipfile
from dataclasses import asdict
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from activeslam.apps.evaluation.level import LevelRun
from activeslam.errors import ActiveSLAMError

__all__ = ["LevelCache", "level_key"]

_FORMAT = 2
"""2: levels also store the per-frame warning signals (``frame_signals``)."""
_LISTING_FIELDS = ("levels", "include_clean")
_PERTURBATION_FIELDS = ("noise", "clip_min", "pgd_steps", "pgd_step_size", "stealth_penalty")
"""Config fields that only shape the perturbation: a clean level does not depend on them,
so a Gaussian and an FGSM sweep of one agent share their clean level."""
_MODE_FIELDS = {"risk": "risk-averse"}
"""Config fields read by one acting mode only: in the key of that mode's levels alone."""


def _checkpoint_digest(checkpoint) -> str | None:
    """SHA-256 of a checkpoint dir's weights and metadata; None for a baseline."""
    root = Path(str(checkpoint))
    files = [root / "model.safetensors", root / "meta.json"]
    if not all(f.is_file() for f in files):
        return None
    h = hashlib.sha256()
    for f in files:
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def level_key(checkpoint, cfg, noise: str, level: float, threshold: float | None) -> dict:
    """Everything a level's numbers depend on (JSON-able)."""
    skip = _LISTING_FIELDS + (_PERTURBATION_FIELDS if noise == "none" else ())
    skip += tuple(f for f, mode in _MODE_FIELDS.items() if cfg.mode != mode)
    skip += ("variance",) if cfg.variance else ()  # the default: keys from before it match
    config = {k: v for k, v in asdict(cfg).items() if k not in skip}
    digest = _checkpoint_digest(checkpoint)
    return {
        "format": _FORMAT,
        "agent": digest if digest is not None else str(checkpoint),
        "config": json.loads(json.dumps(config, default=str)),
        "noise": noise,
        "level": float(level),
        "threshold": None if threshold is None else float(threshold),
    }


def _key_sha(key: dict) -> str:
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


@lru_cache(maxsize=1)
def code_version() -> dict[str, str | None]:
    """The package version and, in a git checkout, its commit (provenance of a level)."""
    from activeslam import __version__

    commit = None
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
            text=True, timeout=10, check=False,
        )  # fmt: skip
        commit = (out.stdout.strip() or None) if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return {"activeslam": __version__, "commit": commit}


def _atomic(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".part")
    write(tmp)
    os.replace(tmp, path)


class LevelCache:
    """Stored results of finished levels under ``root`` (``OUT/levels``)."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def _paths(self, name: str) -> tuple[Path, Path]:
        stem = name.replace(":", "_")
        return self.root / f"{stem}.json", self.root / f"{stem}.npz"

    def load(self, name: str, key: dict) -> LevelRun | None:
        """The stored level ``name`` if it exists and was made under ``key``, else None."""
        jpath, npath = self._paths(name)
        if not (jpath.is_file() and npath.is_file()):
            return None
        try:
            doc = json.loads(jpath.read_text())
            if doc.get("key") != key:
                return None
            with np.load(npath, allow_pickle=False) as z:
                # arrays of another key next to this JSON (a kill between two stores)
                if "key_sha" in z.files and str(z["key_sha"]) != _key_sha(key):
                    return None
                arrays = _arrays(z, dict(doc["trajectory"]))
            run = LevelRun.from_parts(doc["result"], arrays)
        except (OSError, ValueError, KeyError, TypeError, ActiveSLAMError, zipfile.BadZipFile):
            return None  # unreadable: run the level again
        code = doc.get("code")
        if code is not None and code != code_version():
            warnings.warn(
                f"{jpath}: reusing a level stored by activeslam {code}, running "
                f"{code_version()} (the key covers checkpoint and config, not the code)",
                stacklevel=2,
            )
        return run

    def store(self, name: str, key: dict, run: LevelRun) -> None:
        """Write one finished level (arrays first, then the JSON that marks it complete)."""
        self.root.mkdir(parents=True, exist_ok=True)
        jpath, npath = self._paths(name)
        traj = run.trajectory or {}
        arrays = {
            "frame_variance": np.asarray(run.frame_variance),
            "frame_epoch": np.asarray(run.frame_epoch),
            **{f"trajectory/{k}": v for k, v in traj.items() if isinstance(v, np.ndarray)},
            **{f"signals/{k}": np.asarray(v) for k, v in run.frame_signals.items()},
            "key_sha": np.asarray(_key_sha(key)),
        }

        def write_npz(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez_compressed(fh, **arrays)

        jpath.unlink(missing_ok=True)  # never an old JSON next to new arrays
        _atomic(npath, write_npz)
        doc = {
            "key": key,
            "code": code_version(),
            "result": run.plain(),
            "trajectory": {k: v for k, v in traj.items() if not isinstance(v, np.ndarray)},
        }
        _atomic(jpath, lambda tmp: tmp.write_text(json.dumps(_plain(doc))))


def _arrays(z, trajectory: dict[str, Any]) -> dict[str, Any]:
    """A stored level's arrays (:class:`LevelRun` fields) from its ``.npz``."""
    signals = {}
    for k in z.files:
        if k.startswith("trajectory/"):
            trajectory[k.removeprefix("trajectory/")] = z[k]
        elif k.startswith("signals/"):
            signals[k.removeprefix("signals/")] = z[k]
    return {"frame_variance": z["frame_variance"], "frame_epoch": z["frame_epoch"],
            "frame_signals": signals, "trajectory": trajectory}  # fmt: skip


def _plain(x):
    """JSON-able copy (numpy scalars to Python; non-finite floats kept as JSON allows)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.floating | np.integer | np.bool_):
        return x.item()
    return x
