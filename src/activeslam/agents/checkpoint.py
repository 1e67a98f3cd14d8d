"""Checkpoints: safetensors tensors plus JSON metadata, written atomically.

A checkpoint is a directory ``DIR`` with ``model.safetensors`` (every state-dict
tensor, prefixed by its part: ``actor.``, ``critic.``, ...) and ``meta.json``
(config, architecture fingerprint, versions, step, plus JSON-able training
state such as optimiser hyperparameters and RNG states). Both files are written
to temporaries and renamed, and ``meta.json`` last, so a run killed mid-write
leaves the previous checkpoint intact. Pickles are never loaded.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from activeslam.errors import CheckpointError

__all__ = ["save_checkpoint", "load_checkpoint", "architecture_fingerprint", "versions"]

MODEL_FILE = "model.safetensors"
META_FILE = "meta.json"
FORMAT = 1


def versions() -> dict[str, str]:
    import numpy

    from activeslam import __version__

    return {
        "activeslam": __version__,
        "torch": torch.__version__,
        "numpy": numpy.__version__,
        "python": platform.python_version(),
    }


def architecture_fingerprint(state: dict[str, torch.Tensor]) -> str:
    """A hash of tensor names and shapes: equal iff the architectures match."""
    h = hashlib.sha256()
    for name in sorted(state):
        h.update(f"{name}:{tuple(state[name].shape)};".encode())
    return h.hexdigest()[:16]


def _atomic_write_bytes(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    with open(tmp, "rb+") as fh:
        os.fsync(fh.fileno())
    tmp.replace(path)


def save_checkpoint(
    directory: str | Path,
    parts: dict[str, dict[str, torch.Tensor]],
    meta: dict[str, Any],
) -> Path:
    """Save state dicts ``parts`` (e.g. ``{"actor": ..., "critic": ...}``) and ``meta``."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    flat = {
        f"{part}.{name}": t.detach().cpu().contiguous()
        for part, state in parts.items()
        for name, t in state.items()
    }
    fingerprints = {part: architecture_fingerprint(state) for part, state in parts.items()}
    full_meta = {"format": FORMAT, "versions": versions(), "fingerprints": fingerprints, **meta}
    _atomic_write_bytes(directory / MODEL_FILE, lambda p: save_file(flat, str(p)))
    text = json.dumps(full_meta, indent=2, default=_json_default)
    _atomic_write_bytes(directory / META_FILE, lambda p: p.write_text(text))
    return directory


def _json_default(obj):
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "item"):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def load_checkpoint(directory: str | Path) -> tuple[dict[str, dict[str, torch.Tensor]], dict]:
    """Load ``(parts, meta)`` from a checkpoint directory (or its ``meta.json``)."""
    directory = Path(directory)
    if directory.name in (META_FILE, MODEL_FILE):
        directory = directory.parent
    meta_path, model_path = directory / META_FILE, directory / MODEL_FILE
    if not meta_path.exists() or not model_path.exists():
        raise CheckpointError(f"{directory}: not a checkpoint (needs {META_FILE} and {MODEL_FILE})")
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{meta_path}: unreadable checkpoint metadata ({exc})") from None
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{meta_path}: unsupported checkpoint format {meta.get('format')!r}")
    try:
        flat = load_file(str(model_path))
    except Exception as exc:  # safetensors raises its own error types
        raise CheckpointError(f"{model_path}: corrupt tensor file ({exc})") from None
    parts: dict[str, dict[str, torch.Tensor]] = {}
    for key, tensor in flat.items():
        part, _, name = key.partition(".")
        parts.setdefault(part, {})[name] = tensor
    return parts, meta


def load_state_checked(module: torch.nn.Module, state: dict[str, torch.Tensor], where: str) -> None:
    """``module.load_state_dict(state)`` with a clear error on an architecture mismatch."""
    own = module.state_dict()
    if architecture_fingerprint(own) != architecture_fingerprint(state):
        missing = sorted(set(own) - set(state))[:3]
        unexpected = sorted(set(state) - set(own))[:3]
        shapes = [
            f"{k}: {tuple(state[k].shape)} vs {tuple(own[k].shape)}"
            for k in sorted(set(own) & set(state))
            if own[k].shape != state[k].shape
        ][:3]
        raise CheckpointError(
            f"{where}: checkpoint architecture does not match "
            f"(missing {missing}, unexpected {unexpected}, shape mismatches {shapes})"
        )
    module.load_state_dict(state)


def export_policy(checkpoint: str | Path, out: str | Path, provenance: dict[str, Any]) -> Path:
    """Copy a training checkpoint's actor and critic (no optimiser or RNG state) to ``out``.

    ``provenance`` (e.g. the exact command and seed that trained it, its evaluation) is
    stored in ``meta.json`` under ``provenance``. The result loads with ``load_actor``.
    """
    parts, meta = load_checkpoint(checkpoint)
    keep = {k: parts[k] for k in ("actor", "critic") if k in parts}
    slim = {
        k: meta[k] for k in ("kind", "agent", "config", "step", "updates", "epoch") if k in meta
    }
    slim["provenance"] = provenance
    return save_checkpoint(out, keep, slim)


__all__ += ["load_state_checked", "export_policy"]
