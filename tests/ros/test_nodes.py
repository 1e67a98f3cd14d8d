"""The sim and agent nodes together, as processes: the robot drives, every topic flows at
its documented rate, SIGINT stops both cleanly and the recording reads back."""

from __future__ import annotations

import math

import numpy as np
import pytest

from activeslam.ros.topics import AGENT_TOPICS, FRAMES, SIM_TOPICS, UNCERTAINTY_FIELDS

pytest.importorskip("rclpy")

MOVE_WITHIN_S = 10.0
"""From the agent's first /cmd_vel (both nodes up): the probe's window."""
UP_WITHIN_S = 30.0
"""From launching both processes to the agent's first /cmd_vel (7-17 s on the loaded
2-core development machine: Python, torch, gtsam and numba start-up)."""


def _rate(times: list[float], start: float, end: float) -> float:
    """Messages per second inside [start, end] (from the first to the last one there)."""
    t = np.array([x for x in times if start <= x <= end])
    if len(t) < 2:
        return 0.0
    return (len(t) - 1) / (t[-1] - t[0])


def test_the_nodes_come_up_and_the_robot_moves_half_a_metre(scenario):
    """Both nodes up within 30 s of launch; then within 10 s the /odom path (respawn jumps
    left out) is >= 0.5 m."""
    p = scenario["probe"]
    assert p["window_start"] is not None, f"no /cmd_vel came: {scenario['logs']}"
    up = p["window_start"] - scenario["t0"]
    assert up <= UP_WITHIN_S, f"the agent's first command came {up:.1f} s after launch"
    odom = np.array(p["odom"])
    keep = (odom[:, 0] >= p["window_start"]) & (odom[:, 0] <= p["window_start"] + MOVE_WITHIN_S)
    steps = np.hypot(*np.diff(odom[keep, 1:], axis=0).T)
    path = steps[steps < 0.2].sum()  # 0.1 m/s at 5 Hz moves 0.02 m a step; a respawn jumps
    assert path >= 0.5, f"moved {path:.2f} m in {MOVE_WITHIN_S} s; logs: {scenario['logs']}"


@pytest.mark.parametrize("topic", [t for t in (*SIM_TOPICS, *AGENT_TOPICS) if t.rate],
                         ids=lambda t: t.name)  # fmt: skip
def test_every_topic_at_its_documented_rate(scenario, topic):
    p = scenario["probe"]
    assert p["window_start"] is not None, f"no /cmd_vel came: {scenario['logs']}"
    rate = _rate(p["arrivals"][topic.name], p["window_start"], p["window_end"])
    assert rate == pytest.approx(topic.rate, rel=0.2), (topic.name, rate)


def test_latched_and_tf_frames(scenario):
    """/tf_static arrived (latched); /tf and /tf_static hold the REP 105 tree."""
    p = scenario["probe"]
    assert p["arrivals"]["/tf_static"], "no /tf_static"
    frames = {tuple(f) for f in p["frames"]}
    assert {(FRAMES["map"], FRAMES["odom"]), (FRAMES["odom"], FRAMES["base"]),
            (FRAMES["base"], FRAMES["scan"]), (FRAMES["base"], FRAMES["camera"])} <= frames  # fmt: skip


def test_depth_image_and_uncertainty_messages(scenario):
    last = scenario["probe"]["last"]
    assert last["/camera/depth/image_raw"] == {"encoding": "32FC1", "shape": [32, 32],
                                               "frame": FRAMES["camera"]}  # fmt: skip
    u = last["/action_uncertainty"]
    assert u["label"] == ",".join(UNCERTAINTY_FIELDS)
    variance, alarm, action, *probs = u["data"]
    assert variance >= 0 and alarm in (0.0, 1.0) and action in (0.0, 1.0, 2.0)
    assert alarm == float(variance > 0.05)
    assert sum(probs) == pytest.approx(1.0, abs=1e-4) and int(action) == int(np.argmax(probs))


def test_sigint_stops_both_nodes_and_finishes_the_recording(scenario):
    from activeslam.ros.record import read_mcap

    assert scenario["codes"] == {"agent": 0, "sim": 0}, scenario["logs"]
    assert "wrote" in scenario["logs"]["sim"]
    counts: dict[str, int] = {}
    last_odom = None
    for topic, msg, _ in read_mcap(scenario["record"]):
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/odom":
            last_odom = msg
    assert set(counts) == {t.name for t in SIM_TOPICS}
    steps = counts["/odom"]
    assert counts["/scan"] == counts["/tf"] == counts["/camera/depth/image_raw"] == steps
    assert counts["/tf_static"] == 1 and counts["/map"] == math.ceil(steps / 5)
    # The probe saw the recorded robot: its last /odom is one of the recorded poses' path.
    seen = np.array(scenario["probe"]["odom"])[:, 1:]
    last = np.array([last_odom.pose.pose.position.x, last_odom.pose.pose.position.y])
    assert np.min(np.hypot(*(seen - last).T)) < 0.25
