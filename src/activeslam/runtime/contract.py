"""What an exported actor (``activeslam export``) promises its runner: names and metadata.

The ONNX file of an actor has one input, :data:`INPUT_NAME` (B, 1, 32, 32) float32 depth
in metres, and the outputs of :data:`OUTPUTS` for its agent kind. Its ``metadata_props``
hold the keys of :data:`REQUIRED_KEYS` (JSON values where noted), written by
:mod:`activeslam.agents.onnx_export` and read back by :func:`read_spec`. This module
imports neither torch nor onnxruntime (docs/deploy.md).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

from activeslam.errors import ActiveSLAMError

__all__ = [
    "FORMAT",
    "INPUT_NAME",
    "KEYS",
    "OUTPUTS",
    "REQUIRED_KEYS",
    "FrameError",
    "ModelError",
    "ModelSpec",
    "read_spec",
]

FORMAT = "1"
"""Version of this contract (``activeslam.format``)."""
INPUT_NAME = "depth"
OUTPUTS = {
    "bayes": ("probs", "probs_cov", "logits", "logits_cov"),
    "det": ("probs", "logits"),
}
"""Output names per agent kind: action probabilities mu (B, A) and their covariance
Sigma (B, A, A), the logits' mean (B, A) and covariance (B, A, A) before the softmax."""

KEYS = {
    "format": "activeslam.format",
    "agent": "activeslam.agent",
    "input": "activeslam.input",  # JSON: name, shape, dtype, unit, invalid, near, far
    "outputs": "activeslam.outputs",  # JSON list of {name, shape, meaning}
    "actions": "activeslam.actions",  # JSON list of {name, v, w}
    "checkpoint": "activeslam.checkpoint",  # JSON: model_sha256, fingerprints, world, step
    "versions": "activeslam.versions",  # JSON: the exporting packages' versions
}
REQUIRED_KEYS = ("format", "agent", "input", "outputs", "actions", "checkpoint")


class ModelError(ActiveSLAMError):
    """An actor model file is missing, unreadable, or not an ``activeslam export``."""


class FrameError(ActiveSLAMError, ValueError):
    """A depth frame given to the runtime has the wrong shape, type or values."""


@dataclass(frozen=True)
class ModelSpec:
    """The parsed metadata of an exported actor."""

    agent: str
    input: dict[str, Any]
    outputs: tuple[str, ...]
    actions: tuple[str, ...]
    checkpoint: dict[str, Any]
    raw: dict[str, str]

    @property
    def frame_shape(self) -> tuple[int, int, int]:
        """(1, H, W) of one frame."""
        return tuple(int(d) for d in self.input["shape"][1:])  # type: ignore[return-value]


def _json(meta: dict[str, str], key: str, where: str) -> Any:
    try:
        return json.loads(meta[KEYS[key]])
    except ValueError:
        raise ModelError(f"{where}: metadata {KEYS[key]} is not JSON") from None


def read_spec(meta: dict[str, str], where: str) -> ModelSpec:
    """The :class:`ModelSpec` of ``meta`` (an ONNX model's ``metadata_props``), or a
    one-line :class:`ModelError` naming what is missing."""
    missing = [KEYS[k] for k in REQUIRED_KEYS if KEYS[k] not in meta]
    if missing:
        raise ModelError(
            f"{where}: not an activeslam actor export (metadata without {', '.join(missing)}); "
            "make one with: activeslam export CHECKPOINT --format onnx --out FILE.onnx"
        )
    if meta[KEYS["format"]] != FORMAT:
        raise ModelError(f"{where}: export format {meta[KEYS['format']]!r}, expected {FORMAT!r}")
    agent = meta[KEYS["agent"]]
    if agent not in OUTPUTS:
        raise ModelError(f"{where}: unknown agent kind {agent!r} (one of {', '.join(OUTPUTS)})")
    spec = _json(meta, "input", where)
    spec = spec if isinstance(spec, dict) else {}
    shape = spec.get("shape")
    if (
        spec.get("name") != INPUT_NAME
        or not isinstance(shape, list)
        or len(shape) != 4
        or not all(isinstance(d, int) and d > 0 for d in shape[1:])
    ):
        raise ModelError(f"{where}: metadata {KEYS['input']} is not a (B, 1, H, W) input")
    return ModelSpec(agent, spec, _names(meta, "outputs", where), _names(meta, "actions", where),
                     _json(meta, "checkpoint", where), dict(meta))  # fmt: skip


def _names(meta: dict[str, str], key: str, where: str) -> tuple[str, ...]:
    """The ``name`` fields of the JSON list under ``key``."""
    try:
        return tuple(str(item["name"]) for item in _json(meta, key, where))
    except (TypeError, KeyError):
        raise ModelError(f"{where}: metadata {KEYS[key]} is not a list of named items") from None
