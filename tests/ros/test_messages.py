"""Sim state -> ROS message dicts (no ROS needed): frames, conventions, round trips."""

from __future__ import annotations

import math

import numpy as np
import pytest

from activeslam.ros import messages
from activeslam.ros.agent import observation
from activeslam.ros.driver import SimDriver
from activeslam.ros.topics import FRAMES, SIM_TOPICS, UNCERTAINTY_FIELDS
from activeslam.slam import se2


@pytest.fixture(scope="module")
def driven():
    """circuit2, 12 steps forward-left, then the last frame."""
    d = SimDriver("circuit2", seed=0)
    frame = d.frame
    for _ in range(12):
        frame = d.step(0.1, 0.2)
    return d, frame


@pytest.mark.parametrize("yaw", [0.0, 0.3, -1.2, math.pi - 1e-9, -math.pi + 1e-3])
def test_quaternion_and_back(yaw):
    q = messages.quaternion(yaw)
    assert math.isclose(sum(v * v for v in q.values()), 1.0)
    assert messages.yaw_of(q) == pytest.approx(yaw, abs=1e-9)


def test_planar_covariance_fills_x_y_yaw_of_the_6x6():
    c3 = np.array([[1.0, 2, 3], [2, 4, 5], [3, 5, 6]])
    c6 = np.array(messages.covariance6(c3)).reshape(6, 6)
    assert np.array_equal(c6[np.ix_([0, 1, 5], [0, 1, 5])], c3)
    assert c6.sum() == c3.sum()


def test_stamp_splits_seconds():
    assert messages.stamp(12.25) == {"sec": 12, "nanosec": 250_000_000}


def test_scan_angles_and_ranges_are_the_lidars(driven):
    d, frame = driven
    lid = d.config.lidar
    scan = messages.laser_scan(1.0, frame.lidar, lid, d.dt)
    angles = scan["angle_min"] + scan["angle_increment"] * np.arange(len(scan["ranges"]))
    assert np.allclose(angles, lid.angles, atol=1e-12)
    assert scan["angle_max"] == pytest.approx(angles[-1])
    assert np.array_equal(np.array(scan["ranges"], dtype=np.float32), frame.lidar)
    assert scan["header"]["frame_id"] == FRAMES["scan"] and scan["scan_time"] == d.dt


def test_map_to_odom_times_odom_is_the_slam_pose(driven):
    """REP 105: T_map_odom * T_odom_base = T_map_base (the SLAM estimate)."""
    _, frame = driven
    tf = messages.sim_messages(frame, SimDriver("circuit2").config)["/tf"]["transforms"]
    (m, o), = [(t, u) for t in tf for u in tf if t["child_frame_id"] == FRAMES["odom"]
               and u["child_frame_id"] == FRAMES["base"]]  # fmt: skip

    def pose(t):
        tr = t["transform"]
        return (tr["translation"]["x"], tr["translation"]["y"], messages.yaw_of(tr["rotation"]))

    assert m["header"]["frame_id"] == FRAMES["map"] and o["header"]["frame_id"] == FRAMES["odom"]
    assert np.allclose(se2.compose(pose(m), pose(o)), frame.slam_pose, atol=1e-9)
    assert np.allclose(pose(o), frame.odom, atol=1e-9)


def test_depth_round_trip_gives_the_envs_observation():
    """Sim depth -> 32FC1 (NaN = invalid) -> the agent's observation = the env's obs."""
    from activeslam.envs import ActiveSLAMEnv

    env = ActiveSLAMEnv(world="circuit2")
    obs, _ = env.reset(seed=0)
    frame = SimDriver("circuit2", seed=0).frame
    img = messages.depth_image(0.0, frame.depth)
    assert img["encoding"] == "32FC1" and img["step"] == 4 * 32 and len(img["data"]) == 4096
    raw = np.frombuffer(img["data"], dtype="<f4").reshape(32, 32)
    assert np.isnan(raw).sum() == (frame.depth == 0).sum() > 0  # the sky reads NaN
    back = messages.depth_from_image(img)
    assert np.array_equal(back, frame.depth)
    assert np.array_equal(observation(back), obs[None])


def test_16uc1_millimetres_and_other_sizes():
    mm = np.full((64, 48), 1500, dtype="<u2")
    mm[0, 0] = 0
    img = {"height": 64, "width": 48, "encoding": "16UC1", "is_bigendian": 0, "step": 96,
           "data": mm.tobytes()}  # fmt: skip
    depth = messages.depth_from_image(img)
    assert depth[0, 0] == 0 and depth[1, 1] == pytest.approx(1.5)
    obs = observation(depth)
    assert obs.shape == (1, 1, 32, 32) and obs.dtype == np.float32
    far = observation(np.full((32, 32), 9.0))
    assert not far.any()  # beyond the far clip reads 0
    with pytest.raises(ValueError, match="encoding"):
        messages.depth_from_image({**img, "encoding": "rgb8"})


def test_action_uncertainty_layout():
    msg = messages.action_uncertainty(0.02, 1.0, 2, [0.1, 0.2, 0.7])
    assert msg["layout"]["dim"][0]["label"] == ",".join(UNCERTAINTY_FIELDS)
    assert list(msg["data"]) == pytest.approx([0.02, 1.0, 2.0, 0.1, 0.2, 0.7])
    with pytest.raises(ValueError):
        messages.action_uncertainty(0.0, 0.0, 0, [1.0])


def test_every_per_step_topic_is_built(driven):
    d, frame = driven
    built = set(messages.sim_messages(frame, d.config))
    per_step = {t.name for t in SIM_TOPICS if t.name not in ("/map", "/tf_static")}
    assert built == per_step


def test_driver_respawns_after_a_collision_and_keeps_the_map():
    d = SimDriver("circuit2", seed=1)
    frames = [d.step(0.3, 0.0) for _ in range(200)]
    hit = [f for f in frames if f.collided]
    assert hit and d.collisions == len(hit)
    assert np.allclose(hit[0].pose, d.spawn) and np.allclose(hit[0].odom, d.spawn)
    assert d.slam.n_keyframes > 2
