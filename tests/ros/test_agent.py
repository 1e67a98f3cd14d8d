"""The agent node's policy (no ROS): the shipped actors on the sim's depth images."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from activeslam.ros import messages
from activeslam.ros.agent import DepthAgent
from activeslam.ros.driver import SimDriver
from activeslam.sim import THESIS_ACTIONS

MODELS = Path(__file__).resolve().parents[2] / "src/activeslam/models"


@pytest.fixture(scope="module")
def images():
    """12 depth images as the agent node gets them (32FC1 dicts) while driving circuit2."""
    d = SimDriver("circuit2", seed=0)
    out = [d.frame.depth]
    for k in range(11):
        out.append(d.step(0.1, 0.3 * ((k % 3) - 1)).depth)
    return [messages.depth_image(0.0, x) for x in out]


def test_checkpoint_agent_is_the_greedy_actor_policy(images):
    from activeslam.agents import ActorPolicy, load_actor

    policy = ActorPolicy(load_actor(MODELS / "bayes"), "greedy")
    agent = DepthAgent(MODELS / "bayes")
    for img in images:
        depth = messages.depth_from_image(img)
        want = policy.act(depth[None, None])
        got = agent.decide(depth)
        assert got.action == int(want.actions[0])
        assert got.variance == pytest.approx(float(want.signals["variance"][0]), rel=1e-6)
        assert (got.v, got.w) == THESIS_ACTIONS.commands[got.action]
        assert math.isnan(got.alarm)


def test_the_alarm_is_the_monitors_flag(images):
    depth = messages.depth_from_image(images[3])
    low, high = (
        DepthAgent(MODELS / "bayes", threshold=0.0),
        DepthAgent(MODELS / "bayes", threshold=1.0),
    )
    assert low.monitor is not None and low.decide(depth).alarm == 1.0
    assert high.decide(depth).alarm == 0.0
    det = DepthAgent(MODELS / "det", threshold=0.0).decide(depth)
    assert det.variance == 0.0 and det.alarm == 0.0


def test_override_mode_takes_the_threshold_as_tau(images):
    depth = np.stack([messages.depth_from_image(i) for i in images])
    agent = DepthAgent(MODELS / "bayes", mode="override", threshold=0.0)
    decisions = [agent.decide(x) for x in depth]
    assert all(d.alarm == 1.0 for d in decisions)  # every variance > 0: all over tau = 0
    assert not any(d.overridden for d in decisions)  # ...and no action is under it


def test_a_bad_model_is_a_one_line_error(tmp_path):
    from activeslam.errors import ActiveSLAMError

    with pytest.raises(ActiveSLAMError, match="not a checkpoint"):
        DepthAgent(tmp_path)
    with pytest.raises(ActiveSLAMError, match="no such model file"):
        DepthAgent(tmp_path / "missing.onnx")
    with pytest.raises(ActiveSLAMError, match="greedy only"):
        DepthAgent(tmp_path / "x.onnx", mode="sample")


@pytest.mark.slow
def test_onnx_agent_decides_as_the_checkpoint(images, tmp_path):
    """``activeslam ros agent actor.onnx``: the exported actor on onnxruntime (slow: the
    export takes ~20 s)."""
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnxscript")
    from activeslam.apps.export import run_export

    path = run_export(MODELS / "bayes", tmp_path / "bayes.onnx").path
    onnx, torch_agent = (
        DepthAgent(path, threshold=0.01),
        DepthAgent(MODELS / "bayes", threshold=0.01),
    )
    assert onnx.names == THESIS_ACTIONS.names and np.allclose(
        onnx.commands, THESIS_ACTIONS.commands
    )
    for img in images:
        depth = messages.depth_from_image(img)
        a, b = onnx.decide(depth), torch_agent.decide(depth)
        assert a.action == b.action and a.alarm == b.alarm
        assert a.variance == pytest.approx(b.variance, rel=1e-3, abs=1e-7)
