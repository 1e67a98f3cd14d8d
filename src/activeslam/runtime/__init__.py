"""Run an exported actor without torch: ``OnnxActor(path).act(depth)`` on onnxruntime.

The deploy side of ``activeslam export`` (docs/deploy.md): it imports numpy, onnxruntime
and :mod:`activeslam.errors` only, so a robot needs neither torch nor the training stack.

    from activeslam.runtime import OnnxActor
    actor = OnnxActor("actor.onnx")
    actions, probs, cov, variance = actor.act(depth)   # depth (B, 1, 32, 32), metres
"""

from activeslam.runtime.actor import Decision, OnnxActor
from activeslam.runtime.contract import (
    FORMAT,
    INPUT_NAME,
    KEYS,
    OUTPUTS,
    FrameError,
    ModelError,
    ModelSpec,
    read_spec,
)

__all__ = [
    "FORMAT",
    "INPUT_NAME",
    "KEYS",
    "OUTPUTS",
    "Decision",
    "FrameError",
    "ModelError",
    "ModelSpec",
    "OnnxActor",
    "read_spec",
]
