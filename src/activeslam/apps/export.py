"""``activeslam export CHECKPOINT --format onnx --out FILE.onnx``: the actor for a robot.

Loads the actor of a checkpoint directory (:func:`activeslam.agents.load_actor`), exports
it with :func:`activeslam.agents.onnx_export.export_actor` (dynamic batch; mu and Sigma,
plus the logits' mean and covariance, or mu and the logits for the deterministic actor),
checks onnxruntime against PyTorch, and writes the metadata of
:mod:`activeslam.runtime.contract`: the observation spec (the training run's depth
camera), the action names and commands, the agent kind and the checkpoint's SHA-256 and
architecture fingerprints. :class:`activeslam.runtime.OnnxActor` runs the file without
torch (docs/deploy.md).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import onnx
import onnxruntime
import onnxscript
import torch

from activeslam import __version__
from activeslam.agents import load_actor
from activeslam.agents.checkpoint import HASH_KEY, META_FILE, MODEL_FILE, read_meta
from activeslam.agents.onnx_export import export_actor, metadata_json
from activeslam.envs.config import make_env_config
from activeslam.errors import ConfigError
from activeslam.rundir import output_dir
from activeslam.runtime.contract import FORMAT, INPUT_NAME, KEYS, OUTPUTS
from activeslam.sim import THESIS_ACTIONS

__all__ = [
    "FORMATS",
    "ExportResult",
    "actor_metadata",
    "check_output",
    "run_export",
    "training_camera",
]

FORMATS = {"onnx": ".onnx"}
"""Export formats and the file suffix each needs."""


@dataclass(frozen=True)
class ExportResult:
    """What :func:`run_export` wrote and how well it agrees with PyTorch."""

    path: Path
    agent: str
    mu_abs: float
    sigma_rel: float | None
    seconds: float


def check_output(out: str | Path, fmt: str, flag: str = "--out") -> Path:
    """``out`` as the file to write for ``fmt`` (as :func:`activeslam.rundir.output_file`:
    the format's suffix, not a directory, a writable folder), or a one-line ConfigError."""
    if fmt not in FORMATS:
        raise ConfigError(
            f"--format {fmt!r}: unknown export format; use one of {', '.join(FORMATS)}"
        )
    path, suffix = Path(out), FORMATS[fmt]
    if path.suffix.lower() != suffix:
        raise ConfigError(
            f"{flag} {path}: the {fmt} format needs the suffix {suffix} "
            f"(got {path.suffix or 'no suffix'!r})"
        )
    if path.is_dir():
        raise ConfigError(f"{flag} {path}: is a directory")
    output_dir(path.parent if str(path.parent) else Path("."), flag=f"{flag} folder")
    return path


def _observation(camera) -> dict[str, Any]:
    """The input's metadata: the depth frames the actor was trained on."""
    return {
        "name": INPUT_NAME, "shape": ["batch", 1, camera.height, camera.width],
        "dtype": "float32", "unit": "m", "invalid": 0.0, "near": camera.near,
        "far": camera.far, "hfov_rad": camera.hfov, "vfov_rad": camera.vfov,
        "mount_height": camera.mount_height,
        "meaning": "depth camera frames in metres, row 0 at the top; pixels nearer than "
        "near, beyond far or without a return read 0 (invalid)",
    }  # fmt: skip


def _outputs(kind: str, n: int) -> list[dict[str, Any]]:
    about = {
        "probs": (["batch", n], "action probabilities mu (softmax of the logits)"),
        "probs_cov": (["batch", n, n], "covariance Sigma of mu (VDP, first-order softmax)"),
        "logits": (["batch", n], "logit mean before the softmax"),
        "logits_cov": (["batch", n, n], "logit covariance before the softmax (VDP)"),
    }
    return [{"name": k, "shape": about[k][0], "meaning": about[k][1]} for k in OUTPUTS[kind]]


def training_camera(meta: dict[str, Any]):
    """The depth camera of the run that made a checkpoint (its ``config.env``)."""
    config = meta.get("config") or {}
    return make_env_config(None, dict(config.get("env") or {})).sim.camera


def actor_metadata(meta: dict[str, Any], camera, kind: str, directory: str) -> dict[str, str]:
    """The ``metadata_props`` of an export of the checkpoint with ``meta`` (its
    ``meta.json``) trained with ``camera`` (see module docstring)."""
    config = meta.get("config") or {}
    actions = [
        {"name": name, "v": v, "w": w}
        for name, (v, w) in zip(THESIS_ACTIONS.names, THESIS_ACTIONS.commands, strict=True)
    ]
    source = {"model_sha256": meta.get(HASH_KEY), "fingerprints": meta.get("fingerprints"),
              "world": config.get("world"), "step": meta.get("step"),
              "directory": directory}  # fmt: skip
    versions = {"activeslam": __version__, "torch": torch.__version__, "onnx": onnx.__version__,
                "onnxscript": onnxscript.__version__, "onnxruntime": onnxruntime.__version__}  # fmt: skip
    values = {"format": FORMAT, "agent": kind, "input": metadata_json(_observation(camera)),
              "outputs": metadata_json(_outputs(kind, len(actions))), "actions": metadata_json(actions),
              "checkpoint": metadata_json(source), "versions": metadata_json(versions)}  # fmt: skip
    return {KEYS[k]: v for k, v in values.items()}


def run_export(checkpoint: str | Path, out: str | Path, fmt: str = "onnx") -> ExportResult:
    """Export the actor of ``checkpoint`` to ``out`` in ``fmt`` (see module docstring).

    Raises:
        ConfigError: an unknown format or an unusable ``out``.
        CheckpointError: ``checkpoint`` is not a readable A2C checkpoint.
    """
    path = check_output(out, fmt)
    start = time.perf_counter()
    actor = load_actor(checkpoint)
    directory = Path(checkpoint)
    if directory.name in (META_FILE, MODEL_FILE):  # as load_checkpoint accepts
        directory = directory.parent
    meta = read_meta(directory)
    camera = training_camera(meta)
    metadata = actor_metadata(meta, camera, actor.kind, directory.name)
    result = export_actor(actor, path, metadata, far=camera.far)
    return ExportResult(path, actor.kind, result.mu_abs, result.sigma_rel,
                        time.perf_counter() - start)  # fmt: skip
