"""The rclpy side: what a node publishes is byte for byte what a recording holds; tf2_msgs
is there; the launcher refuses a node that could discover other hosts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from activeslam.errors import ConfigError
from activeslam.ros.network import LOCALHOST_ENV, default_to_localhost, is_localhost

HERE = Path(__file__).resolve().parent


def test_the_launcher_refuses_a_node_without_localhost_discovery(launcher):
    for missing in LOCALHOST_ENV:
        env = {k: v for k, v in launcher.env.items() if k != missing}
        with pytest.raises(ConfigError, match="refusing to start a ROS node"):
            launcher.node("sim", "sim", env=env)
    with pytest.raises(ConfigError, match="refusing"):
        launcher.node("sim", "sim", env={**launcher.env, "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
    assert launcher.procs == []  # nothing was started


def test_nodes_default_to_localhost_unless_the_user_chose():
    env: dict[str, str] = {}
    assert default_to_localhost(env) and env == LOCALHOST_ENV
    chosen = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}
    assert not default_to_localhost(chosen) and chosen == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"
    }
    assert not is_localhost({"ROS_LOCALHOST_ONLY": "1"})


def test_published_bytes_equal_the_recorded_bytes(launcher):
    """rclpy reads the MCAP encoder's CDR as the published message, and its own bytes
    differ from them only in (uninitialised) alignment padding."""
    proc = launcher.start("cdr", [str(HERE / "_cdr_check.py")])
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, (launcher.logs / "cdr.log").read_text()[-3000:]
    result = json.loads(out)
    assert len(result["checked"]) == 9 and result["mismatched"] == []
    assert all(result["same_but_padding"].values()), result["same_but_padding"]


def test_ros_help_and_a_bad_record_path_need_no_ros(capsys, tmp_path):
    from activeslam.cli import main

    for argv in (["ros", "--help"], ["ros", "sim", "--help"], ["ros", "agent", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0 and "usage" in capsys.readouterr().out
    assert main(["ros", "sim", "--record", str(tmp_path / "run.bag")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "expected a FILE.mcap" in err


def test_a_node_error_is_one_line_and_exit_2(launcher):
    """A bad world: the node stops at start with the CLI's one-line error (a bad model is
    the agent's CheckpointError / ModelError, tests/ros/test_agent.py)."""
    proc = launcher.node("world", "sim", "--world", "no-such-world")
    assert proc.wait(timeout=60) == 2
    err = [ln for ln in (launcher.logs / "world.log").read_text().splitlines() if ln]
    assert len(err) == 1 and err[0].startswith("activeslam: error: unknown world"), err
