"""A trained actor deciding on one depth image at a time: the agent node's policy.

No ROS here. :class:`DepthAgent` loads a checkpoint directory (the PyTorch actor,
:func:`activeslam.agents.load_actor` + :class:`~activeslam.agents.ActorPolicy`) or an
``activeslam export`` ``.onnx`` file (:class:`activeslam.runtime.OnnxActor`, no torch),
turns a depth image into the actor's observation (metres; non-finite, non-positive,
nearer than the near clip or beyond the far clip -> 0, the thesis's invalid value;
another size is resampled to the model's 32x32 by nearest pixel) and returns the action
with its velocity command, mu, and the variance Sigma[a_hat, a_hat]. With a
``threshold``, :class:`~activeslam.robustness.UncertaintyMonitor` flags frames whose
variance exceeds it (the alarm; for an ONNX model the same comparison is made without
importing the torch-based robustness package).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from activeslam.errors import ConfigError
from activeslam.sim import THESIS_ACTIONS, DepthCameraConfig

__all__ = ["AgentDecision", "DepthAgent", "observation"]


@dataclass(frozen=True)
class AgentDecision:
    action: int
    name: str
    v: float
    """Linear velocity of the action [m/s]."""
    w: float
    """Angular velocity of the action [rad/s]."""
    probs: np.ndarray
    """(A,) mu."""
    variance: float
    """Sigma[a_hat, a_hat] (0 for a deterministic actor)."""
    alarm: float
    """1.0 / 0.0: the monitor's flag; NaN without a threshold."""
    overridden: bool = False


def observation(depth: np.ndarray, shape=(32, 32), near: float = 0.05, far: float = 4.0):
    """The (1, 1, H, W) float32 observation of an (h, w) depth image [m]."""
    img = np.asarray(depth, dtype=np.float32)
    if img.ndim != 2:
        raise ConfigError(f"depth image of shape {img.shape}: expected (rows, columns)")
    if img.shape != tuple(shape):
        rows = ((np.arange(shape[0]) + 0.5) * img.shape[0] / shape[0]).astype(int)
        cols = ((np.arange(shape[1]) + 0.5) * img.shape[1] / shape[1]).astype(int)
        img = img[np.ix_(rows, cols)]
    out = img.copy()
    out[~np.isfinite(out) | (out < near) | (out > far)] = 0.0
    return out[None, None]


class DepthAgent:
    """The actor of ``model`` (a checkpoint directory or an ``.onnx`` file).

    Args:
        model: checkpoint directory (PyTorch) or exported ``.onnx`` (onnxruntime).
        mode: an :data:`activeslam.agents.MODES` entry for a checkpoint (``greedy``
            default; ``override`` uses ``threshold`` as tau); an ONNX model is greedy.
        threshold: the monitor's variance threshold (None: no alarm).
    """

    def __init__(self, model: str | Path, mode: str = "greedy", threshold: float | None = None):
        self.model = Path(model)
        self.threshold = None if threshold is None or math.isnan(threshold) else float(threshold)
        self.monitor = None
        if self.model.suffix == ".onnx":
            self._load_onnx(mode)
        else:
            self._load_checkpoint(mode)

    def _load_onnx(self, mode: str) -> None:
        from activeslam.runtime import KEYS, OnnxActor

        if mode != "greedy":
            raise ConfigError(f"mode {mode!r}: an ONNX actor is greedy only")
        self._onnx = OnnxActor(self.model, threads=1)
        spec = self._onnx.spec
        self.kind, self.names = spec.agent, tuple(spec.actions)
        table = json.loads(spec.raw[KEYS["actions"]])
        self.commands = np.array([[float(a["v"]), float(a["w"])] for a in table])
        self.shape = spec.frame_shape[1:]
        self.near, self.far = float(spec.input.get("near", 0.05)), float(spec.input.get("far", 4.0))
        self._policy = None

    def _load_checkpoint(self, mode: str) -> None:
        import torch

        from activeslam.agents import ActorPolicy, load_actor

        torch.set_num_threads(1)
        actor = load_actor(self.model)
        if self.threshold is not None:
            from activeslam.robustness import UncertaintyMonitor

            self.monitor = UncertaintyMonitor(threshold=self.threshold)
        kw = {} if self.threshold is None else {"threshold": self.threshold}
        self._policy = ActorPolicy(actor, mode, signals=("variance",), **kw)
        self._policy.reset([0])
        self.kind, self.names = actor.kind, THESIS_ACTIONS.names
        self.commands = np.asarray(THESIS_ACTIONS.commands, dtype=np.float64)
        self.shape = (32, 32)
        camera = _checkpoint_camera(self.model)
        self.near, self.far = camera.near, camera.far

    def decide(self, depth: np.ndarray) -> AgentDecision:
        """The action for one (h, w) depth image [m]."""
        obs = observation(depth, self.shape, self.near, self.far)
        if self._policy is None:
            d = self._onnx.act(obs)
            action, probs, variance, over = (
                int(d.actions[0]),
                d.probs[0],
                float(d.variance[0]),
                False,
            )
        else:
            c = self._policy.act(obs)
            action, probs = int(c.actions[0]), c.probs[0]
            variance = float(c.signals["variance"][0])
            over = bool(c.overridden[0]) if c.overridden is not None else False
        if self.threshold is None:
            alarm = math.nan
        elif self.monitor is not None:
            alarm = float(self.monitor.flag([variance])[0])
        else:  # the monitor's rule, without importing torch (the ONNX path)
            alarm = float(variance > self.threshold)
        v, w = self.commands[action]
        return AgentDecision(action, self.names[action], float(v), float(w),
                             np.asarray(probs, dtype=np.float64), variance, alarm, over)  # fmt: skip


def _checkpoint_camera(checkpoint: Path) -> DepthCameraConfig:
    """The depth camera the checkpoint was trained with (its ``config.env``)."""
    from activeslam.config import from_dict

    try:
        env = json.loads((checkpoint / "meta.json").read_text())["config"].get("env") or {}
        cam = (env.get("sim") or {}).get("camera") or {}
        return from_dict(DepthCameraConfig, cam, where=f"{checkpoint}/meta.json:config.env")
    except (OSError, ValueError, KeyError, AttributeError):
        return DepthCameraConfig()
