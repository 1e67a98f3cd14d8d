"""MCAP recordings without ROS: written by McapRecorder / ExploreRecorder, read back with
``mcap`` + ``mcap_ros2``'s decoder; contents against the run that made them."""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest

from activeslam.errors import ConfigError
from activeslam.ros import messages
from activeslam.ros.driver import SimDriver
from activeslam.ros.topics import SIM_TOPICS

pytest.importorskip("mcap_ros2")

from activeslam.ros.record import McapRecorder, check_path, explore_recorder, read_mcap  # noqa: E402


def _read(path):
    out: dict[str, list] = {}
    for topic, msg, t in read_mcap(path):
        out.setdefault(topic, []).append((t, msg))
    return out


def test_a_driven_robot_reads_back_topic_by_topic(tmp_path):
    d = SimDriver("circuit2", seed=0)
    path = tmp_path / "sim.mcap"
    with McapRecorder(path, metadata={"world": "circuit2"}) as rec:
        rec.write("/tf_static", messages.static_transforms(0.0, d.config), 0.0)
        frames = [d.frame] + [d.step(0.1, 0.15) for _ in range(23)]
        for f in frames:
            rec.write_all(messages.sim_messages(f, d.config), f.time)
            if f.step % 5 == 0:
                rec.write("/map", messages.occupancy_grid(f.time, d.slam.occupancy_map()), f.time)
    got = _read(path)
    assert {k: len(v) for k, v in got.items()} == {
        "/tf_static": 1, "/map": 5, **{t.name: 24 for t in SIM_TOPICS if t.rate == 5.0}}  # fmt: skip
    t, odom = got["/odom"][-1]
    last = frames[-1]
    assert t == pytest.approx(last.time) and odom.header.frame_id == "odom"
    p = odom.pose.pose
    assert (p.position.x, p.position.y) == pytest.approx(tuple(last.odom[:2]), abs=1e-12)
    assert messages.yaw_of(p.orientation) == pytest.approx(last.odom[2], abs=1e-9)
    assert odom.twist.twist.linear.x == pytest.approx(0.1)
    _, scan = got["/scan"][-1]
    assert np.array_equal(np.array(scan.ranges, dtype=np.float32), last.lidar)
    _, grid = got["/map"][-1]
    occ = d.slam.occupancy_map()
    assert (grid.info.height, grid.info.width) == occ.data.shape
    assert np.array_equal(np.array(grid.data, dtype=np.int8).reshape(occ.data.shape), occ.data)
    _, img = got["/camera/depth/image_raw"][-1]
    assert np.array_equal(messages.depth_from_image(img), last.depth)


def test_record_path_is_checked(tmp_path):
    with pytest.raises(ConfigError, match="FILE.mcap"):
        check_path(tmp_path / "x.bag")
    with pytest.raises(ConfigError, match="FILE.mcap"):
        check_path(tmp_path)
    (tmp_path / "d.mcap").mkdir()
    with pytest.raises(ConfigError, match="is a directory"):
        check_path(tmp_path / "d.mcap")


def _explore_like_run_explore(tmp_path: Path, steps: int, record: Path):
    """run_explore's loop (env, policy, rollout, _drive) with the recorder wired in the
    way docs/ros.md tells run_explore to: explore_recorder after the reset, close at the end."""
    from activeslam.apps import explore
    from activeslam.policy import make_baseline
    from activeslam.rollout import Rollout
    from activeslam.world import load_world

    w = load_world("circuit2")
    env = explore._make_env(w, steps, None)
    rollout = Rollout(env, make_baseline("frontier"))
    rollout.reset(0)
    log = explore._Log(w)
    log.add(0, rollout.info, env.slams[0])
    recorder = explore_recorder(record, rollout, world="circuit2", seed=0)
    n, _ = explore._drive(rollout, log, steps, False, False)
    recorder.close()
    return env, log, n


def test_an_explore_run_reads_back_against_its_log(tmp_path):
    record = tmp_path / "explore.mcap"
    env, log, n = _explore_like_run_explore(tmp_path, 42, record)
    got = _read(record)
    per_step = n + 1  # the reset, then one per step
    assert {k: len(v) for k, v in got.items()} == {
        "/tf_static": 1, "/scan": per_step, "/odom": per_step, "/tf": per_step,
        "/pose_covariance": per_step, "/map": math.ceil(per_step / 5) + (n % 5 != 0)}  # fmt: skip
    dt = env.config.sim.robot.dt
    times = np.array([t for t, _ in got["/odom"]])
    assert np.allclose(times, np.arange(per_step) * dt)
    odom = np.array([[m.pose.pose.position.x, m.pose.pose.position.y,
                      messages.yaw_of(m.pose.pose.orientation)] for _, m in got["/odom"]])  # fmt: skip
    assert np.allclose(odom, np.array(log.odom), atol=1e-9)
    _, est = got["/pose_covariance"][-1]
    slam = env.slams[0]
    assert (est.pose.pose.position.x, est.pose.pose.position.y) == pytest.approx(
        tuple(slam.pose[:2]), abs=1e-9)  # fmt: skip
    _, grid = got["/map"][-1]
    assert np.array_equal(np.array(grid.data, dtype=np.int8),
                          slam.occupancy_map().data.ravel())  # fmt: skip


def test_run_explore_record_writes_the_run(tmp_path):
    """Once run_explore takes ``record=`` (docs/ros.md): the file next to the run's files,
    its last /odom = the last pose of traj_odom.tum."""
    from activeslam.apps.explore import run_explore
    from activeslam.slam.metrics import read_tum

    if "record" not in inspect.signature(run_explore).parameters:
        pytest.skip("run_explore has no record= yet (wiring in docs/ros.md)")
    record = tmp_path / "run.mcap"
    result = run_explore("forward", "circuit2", 30, 0, tmp_path / "out", record=record)
    got = _read(record)
    assert len(got["/odom"]) == result.steps + 1
    _, odom = read_tum(tmp_path / "out" / result.files["odom"])
    _, last = got["/odom"][-1]
    assert (last.pose.pose.position.x, last.pose.pose.position.y) == pytest.approx(
        tuple(odom[-1, :2]), abs=1e-6)  # fmt: skip


def test_schemas_match_the_installed_ros_definitions():
    """The embedded .msg texts are the installed packages' (comments stripped)."""
    import re
    import sys

    from activeslam.ros.msgdefs import MESSAGE_DEFINITIONS

    share = Path(sys.prefix) / "share"
    if not (share / "sensor_msgs" / "msg" / "LaserScan.msg").exists():
        pytest.skip("no ROS interface packages installed")
    for type_name, text in MESSAGE_DEFINITIONS.items():
        for section in [f"MSG: {type_name.replace('/msg/', '/')}\n" + text.split("=" * 80)[0],
                        *text.split("=" * 80 + "\n")[1:]]:  # fmt: skip
            head, _, body = section.partition("\n")
            pkg, name = head.removeprefix("MSG: ").split("/")
            msg = share / pkg / "msg" / f"{name}.msg"
            if not msg.exists():
                continue  # tf2_msgs: not in the wheels (tf2_build makes it)
            fields = [" ".join(ln.split("#")[0].split()) for ln in msg.read_text().splitlines()]
            assert [f for f in fields if f] == body.strip().splitlines(), type_name
            assert not re.search(r"#", body)


def test_the_fast_byte_tail_equals_the_plain_serializer():
    from activeslam.ros.cdr import _encoder, encode
    from activeslam.world import OccupancyMap

    rng = np.random.default_rng(0)
    for rows, cols in [(1, 1), (3, 5), (17, 23)]:
        occ = OccupancyMap(rng.choice([-1, 0, 100], size=(rows, cols)), 0.05, (-1.0, 2.0, 0.3))
        msg = messages.occupancy_grid(1.5, occ)
        plain = _encoder("nav_msgs/msg/OccupancyGrid")(msg)
        assert encode("nav_msgs/msg/OccupancyGrid", msg) == plain


def test_rosbags_reads_the_recording(tmp_path):
    """A second reader with its own CDR and .msg parser (rosbags) gets the same messages."""
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader

    d = SimDriver("circuit2", seed=2)
    path = tmp_path / "sim.mcap"
    with McapRecorder(path) as rec:
        rec.write("/tf_static", messages.static_transforms(0.0, d.config), 0.0)
        for _ in range(6):
            f = d.step(0.1, -0.3)
            rec.write_all(messages.sim_messages(f, d.config), f.time)
        rec.write("/map", messages.occupancy_grid(f.time, d.slam.occupancy_map()), f.time)
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/odom":
                last = msg
            if conn.topic == "/map":
                grid = msg
    assert counts == {
        "/tf_static": 1,
        "/map": 1,
        **{t.name: 6 for t in SIM_TOPICS if t.rate == 5.0},
    }
    assert (last.pose.pose.position.x, last.pose.pose.position.y) == pytest.approx(
        tuple(f.odom[:2])
    )
    assert np.array_equal(np.asarray(grid.data).reshape(grid.info.height, grid.info.width),
                          d.slam.occupancy_map().data)  # fmt: skip


def test_evaluate_record_writes_epoch_0_of_the_clean_level(tiny_checkpoints, tmp_path):
    from activeslam.apps.evaluation import EvalConfig, evaluate

    cfg = EvalConfig(noise="gaussian", levels=(0.1,), epochs=2, epoch_steps=30, robots=1,
                     seed=3)  # fmt: skip
    path = tmp_path / "epoch.mcap"
    result = evaluate(tiny_checkpoints["det"], cfg, tmp_path / "run", record=path)
    got: dict[str, list] = {}
    for topic, msg, _ in read_mcap(path):
        got.setdefault(topic, []).append(msg)
    assert {"/scan", "/odom", "/tf", "/tf_static", "/map", "/pose_covariance",
            "/camera/depth/image_raw"} <= set(got)  # fmt: skip
    assert len(got["/odom"]) == len(got["/camera/depth/image_raw"]) == cfg.epoch_steps + 1
    clean = next(
        r for r in json_records(tmp_path / "run") if r["label"] == "clean" and r["epoch"] == 0
    )
    first = got["/odom"][0].pose.pose.position
    assert (first.x, first.y) == pytest.approx(clean["spawn"][:2], abs=1e-6)  # its start pose
    assert result.levels[0].label == "clean"


def json_records(run_dir: Path) -> list[dict]:
    import json

    return json.loads((run_dir / "epochs.json").read_text())
