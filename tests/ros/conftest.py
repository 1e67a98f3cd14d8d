"""Fixtures of the ROS 2 tests: nodes as subprocesses, on this host only.

Every process that may call ``rclpy.init`` is started by :class:`Launcher`, which refuses
an environment without ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and
``ROS_LOCALHOST_ONLY=1`` (:func:`activeslam.ros.network.require_localhost`); the test
process itself never initialises rclpy.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from activeslam.ros.network import localhost_env, require_localhost

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
BAYES = REPO / "src/activeslam/models/bayes"


class Launcher:
    """Starts processes with a checked environment and stops them all at teardown."""

    def __init__(self, env: dict[str, str], logs: Path):
        self.env = env
        self.logs = logs
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(
        self, name: str, argv: list[str], env: dict[str, str] | None = None, **popen
    ) -> subprocess.Popen:
        env = self.env if env is None else env
        require_localhost(env)  # refuse before anything can call rclpy.init
        log = self.logs / f"{name}.log"
        with open(log, "w") as err:  # the child holds its own copy
            proc = subprocess.Popen([sys.executable, *argv], env=env, cwd=REPO,
                                    stdout=subprocess.PIPE, stderr=err, text=True,
                                    **popen)  # fmt: skip
        self.procs.append((proc, log))
        return proc

    def node(self, name: str, *args: str, env: dict[str, str] | None = None,
             **popen) -> subprocess.Popen:  # fmt: skip
        """``activeslam ros ARGS`` (the CLI, as a user runs it)."""
        return self.start(name, ["-m", "activeslam.cli", "ros", *args], env=env, **popen)

    def stop(self, proc: subprocess.Popen, timeout: float = 15.0) -> int:
        """SIGINT, as Ctrl-C does; kill if it does not end within ``timeout``."""
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            return proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return -9

    def stop_all(self) -> None:
        for proc, _ in self.procs:
            self.stop(proc)


def _domain_id() -> str:
    """A ROS domain (1-100) per pytest-xdist worker of this pytest session: distinct for the
    workers of one session (at most 4), and shifted by the session's process id, so nodes
    of tests that run side by side, or of two sessions, do not see each other's topics."""
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    session = os.getppid() if "PYTEST_XDIST_WORKER" in os.environ else os.getpid()
    return str(1 + (worker + 4 * (session % 25)) % 100)


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory) -> dict[str, str]:
    """The nodes' environment: localhost discovery in this worker's domain, one thread, a
    tf2_msgs cache built once."""
    pytest.importorskip("rclpy")
    cache = tmp_path_factory.mktemp("ros-cache")
    env = localhost_env({**os.environ, "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1",
                         "ACTIVESLAM_ROS_CACHE": str(cache),
                         "ROS_DOMAIN_ID": _domain_id()})  # fmt: skip
    require_localhost(env)
    build = subprocess.run([sys.executable, "-c", "from activeslam.ros.tf2_build import "
                            "ensure_tf2_msgs; ensure_tf2_msgs()"], env=env, capture_output=True,
                           text=True, timeout=120)  # fmt: skip
    assert build.returncode == 0, build.stderr[-2000:]
    return env


@pytest.fixture
def launcher(ros_env, tmp_path):
    run = Launcher(ros_env, tmp_path)
    yield run
    run.stop_all()


@pytest.fixture(scope="module")
def scenario(ros_env, tmp_path_factory):
    """The sim node (recording), the agent node (the shipped Bayes actor, alarm at 0.05) and
    the probe, started together; the probe's JSON once it has watched a 10 s window after
    the agent's first command, the recording, the logs and the nodes' exit codes."""
    logs = tmp_path_factory.mktemp("ros-scenario")
    run = Launcher(ros_env, logs)
    record = logs / "run.mcap"
    t0 = time.monotonic()
    try:
        sim = run.node("sim", "sim", "--record", str(record), "--ros-args", "-p", "world:=circuit2",
                       "-p", "seed:=0")  # fmt: skip
        agent = run.node("agent", "agent", str(BAYES), "--ros-args", "-p", "threshold:=0.05")
        probe = run.start("probe", [str(HERE / "_probe.py"), "--window", "10", "--deadline", "40"])
        out, _ = probe.communicate(timeout=60)
        probed = time.monotonic()
        codes = {"agent": run.stop(agent), "sim": run.stop(sim)}
    finally:
        run.stop_all()
    logs_text = {p.stem: p.read_text() for _, p in run.procs}
    assert out.strip(), f"the probe printed nothing: {logs_text}"
    return {"probe": json.loads(out), "record": record, "codes": codes, "logs": logs_text,
            "t0": t0, "probe_s": probed - t0}  # fmt: skip
