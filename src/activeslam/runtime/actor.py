"""Run an exported actor with onnxruntime alone: depth frames in, actions and variances out.

:class:`OnnxActor` loads a ``.onnx`` file written by ``activeslam export`` (its metadata:
:mod:`activeslam.runtime.contract`) and :meth:`OnnxActor.act` picks the greedy action
``argmax mu`` per frame, as ``ActorPolicy(mode="greedy")`` does, with the thesis's
"Variance" Sigma[a_hat, a_hat] (0 for the deterministic actor, as ``ActorPolicy``'s
``variance`` signal). Imports numpy and onnxruntime only: no torch (docs/deploy.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from activeslam.runtime.contract import INPUT_NAME, FrameError, ModelError, ModelSpec, read_spec

__all__ = ["Decision", "OnnxActor"]


class Decision(NamedTuple):
    """One :meth:`OnnxActor.act` call's result for B frames."""

    actions: np.ndarray
    """(B,) int64 greedy actions, indices into :attr:`OnnxActor.actions`."""
    probs: np.ndarray
    """(B, A) float32 action probabilities mu."""
    covariance: np.ndarray | None
    """(B, A, A) float32 Sigma of mu (Bayesian actor), None for the deterministic one."""
    variance: np.ndarray
    """(B,) float32 Sigma[a_hat, a_hat] (zeros for the deterministic actor)."""


def _session(path: Path, threads: int | None):
    try:
        import onnxruntime as ort
    except ImportError:
        raise ModelError("activeslam.runtime needs onnxruntime (pip install onnxruntime)") from None
    opts = ort.SessionOptions()
    if threads is not None:
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own error types
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"{path}: not a loadable ONNX model ({first})") from None


class OnnxActor:
    """An exported actor (``activeslam export``) on onnxruntime's CPU provider.

    Args:
        path: the ``.onnx`` file.
        threads: onnxruntime's intra-op threads (None: its default, all cores).

    Raises:
        ModelError: a missing or unloadable file, or one without the actor metadata.
    """

    def __init__(self, path: str | Path, threads: int | None = None) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise ModelError(f"{self.path}: no such model file")
        self._session = _session(self.path, threads)
        meta = dict(self._session.get_modelmeta().custom_metadata_map)
        self.spec: ModelSpec = read_spec(meta, str(self.path))
        names = [o.name for o in self._session.get_outputs()]
        if tuple(names) != self.spec.outputs or [i.name for i in self._session.get_inputs()] != [
            INPUT_NAME
        ]:
            raise ModelError(f"{self.path}: its inputs / outputs do not match its metadata")

    @property
    def kind(self) -> str:
        """``bayes`` or ``det``."""
        return self.spec.agent

    @property
    def actions(self) -> tuple[str, ...]:
        """The action names, by index (the thesis's ``forward``, ``left``, ``right``)."""
        return self.spec.actions

    def frames(self, depth) -> np.ndarray:
        """``depth`` as a C-contiguous (B, 1, H, W) float32 batch; (1, H, W) or (H, W) is one
        frame. Raises :class:`FrameError` for another shape, a non-real dtype or a
        non-finite value (invalid pixels must read 0, not NaN)."""
        x = np.asarray(depth)
        want = self.spec.frame_shape
        if x.shape in (want, want[1:]):
            x = x.reshape((1, *want))
        if x.ndim != 4 or x.shape[1:] != want or x.shape[0] < 1:
            raise FrameError(
                f"depth frame of shape {x.shape}: expected (B, {', '.join(map(str, want))}) "
                f"(or one frame {want}), metres, float32"
            )
        if x.dtype.kind not in "fiu":
            raise FrameError(f"depth frame of dtype {x.dtype}: expected real numbers (metres)")
        x = np.ascontiguousarray(x, dtype=np.float32)
        if not np.isfinite(x).all():
            raise FrameError(
                f"depth frame with {int((~np.isfinite(x)).sum())} non-finite values: "
                f"invalid pixels must read {self.spec.input.get('invalid', 0.0)}"
            )
        return x

    def run(self, depth) -> dict[str, np.ndarray]:
        """Every output of the model (:data:`~activeslam.runtime.contract.OUTPUTS`) by name."""
        outs = self._session.run(None, {INPUT_NAME: self.frames(depth)})
        return dict(zip(self.spec.outputs, outs, strict=True))

    def act(self, depth) -> Decision:
        """Greedy actions ``argmax mu``, mu, Sigma (or None) and Sigma[a_hat, a_hat]."""
        out = self.run(depth)
        probs, cov = out["probs"], out.get("probs_cov")
        actions = probs.argmax(-1).astype(np.int64)
        if cov is None:
            variance = np.zeros(len(actions), dtype=np.float32)
        else:
            rows = np.arange(len(actions))
            variance = cov[rows, actions, actions]
        return Decision(actions, probs, cov, variance)
