"""The rclpy side: what a node publishes is byte for byte what a recording holds; tf2_msgs
is there; the launcher refuses a node that could discover other hosts."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path

import pytest

from activeslam.errors import ConfigError
from activeslam.ros.network import LOCALHOST_ENV, default_to_localhost, is_localhost
from activeslam.ros.topics import SIM_RATE, SIM_TOPICS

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


IGNORING_SIGINT = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); "
    "os.execv(sys.executable, [sys.executable, '-m', 'activeslam.cli', *sys.argv[1:]])"
)
"""Ignore SIGINT, then exec the CLI: the ignored disposition survives exec, as a shell's
background job inherits it (no ``preexec_fn``, which is unsafe in a threaded parent)."""


def test_sigint_during_a_publish_still_stops_the_sim_cleanly(launcher, tmp_path):
    """SIGINT shuts rclpy's context down while a tick may be publishing; that publish then
    fails ("publisher's context is invalid") and must end the node as the signal does: exit
    0, recording finished, and no partial step in it (every per-step topic as often).
    Started as a non-interactive shell starts a background job (SIGINT ignored, so Python
    raises no KeyboardInterrupt and rclpy's handler alone acts) at 500 steps/s, the race is
    the rule: exit 1 in 4 of 4 runs before the shutdown fix (spin.py), and a partial last
    step in the recording at once before the record-then-publish fix (sim_node.py)."""
    record = tmp_path / "fast.mcap"
    proc = launcher.start("fast", ["-c", IGNORING_SIGINT, "ros", "sim", "--record",
                                   str(record), "--ros-args", "-p", "rate:=500.0"])  # fmt: skip
    log = launcher.logs / "fast.log"
    deadline = time.monotonic() + 60
    while "steps/s" not in log.read_text() and time.monotonic() < deadline:
        assert proc.poll() is None, log.read_text()[-3000:]
        time.sleep(0.2)
    assert "steps/s" in log.read_text(), "the sim did not start ticking within 60 s"
    time.sleep(2.0)  # ticking
    assert launcher.stop(proc) == 0, log.read_text()[-3000:]
    assert "wrote" in log.read_text() and record.stat().st_size > 0
    from activeslam.ros.record import read_mcap

    counts = Counter(topic for topic, _, _ in read_mcap(record))
    per_step = {t.name: counts[t.name] for t in SIM_TOPICS if t.rate == SIM_RATE}
    assert len(per_step) == 5 and min(per_step.values()) > 10, per_step
    assert len(set(per_step.values())) == 1, per_step  # whole steps only
