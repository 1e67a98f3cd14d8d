"""MCAP recordings of the simulator's ROS 2 topics, written without ROS.

:class:`McapRecorder` writes messages given as dicts (:mod:`activeslam.ros.messages`)
as CDR in the ROS 2 schema of their type (:mod:`activeslam.ros.msgdefs`) with
``mcap-ros2-support``: the ``ros2`` profile that ``ros2 bag record -s mcap`` writes,
which Foxglove opens, ``ros2 bag play`` replays and rosbags converts. ``activeslam ros
sim --record FILE`` records what it publishes; :class:`ExploreRecorder` records an
``activeslam explore`` run (``run_explore(..., record=FILE)``).

Times: a node's recording is stamped with its clock; an explore run has no clock, so
its messages are stamped (and logged) at the simulated time ``step * dt`` from 0.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path

import numpy as np

from activeslam.errors import ConfigError
from activeslam.ros import messages
from activeslam.ros.cdr import encode
from activeslam.ros.msgdefs import definition
from activeslam.ros.topics import MAP_RATE, SIM_TOPICS
from activeslam.sim import THESIS_ACTIONS
from activeslam.slam import se2

__all__ = ["ExploreRecorder", "McapRecorder", "check_path", "explore_recorder", "read_mcap"]

_TYPES = {t.name: t.type for t in SIM_TOPICS}


def _version() -> str:
    from activeslam import __version__

    return __version__


def check_path(path: str | Path, flag: str = "--record") -> Path:
    """``path`` as an MCAP file to write: suffix ``.mcap``, not a directory, its folder
    writable (a one-line ConfigError otherwise)."""
    from activeslam.rundir import output_dir

    path = Path(path)
    if path.suffix != ".mcap":
        raise ConfigError(f"{flag} {path}: expected a FILE.mcap")
    if path.is_dir():
        raise ConfigError(f"{flag} {path}: is a directory")
    output_dir(path.parent if str(path.parent) else Path("."), flag=f"{flag} folder")
    return path


class McapRecorder:
    """An MCAP file of ROS 2 messages (see module docstring).

    Args:
        path: the ``.mcap`` file to write (replaced).
        topics: the topics and their types (default: the simulator's).
        metadata: string pairs stored as the file's ``activeslam`` metadata record.
    """

    def __init__(self, path: str | Path, topics=SIM_TOPICS, metadata: dict | None = None):
        try:
            import mcap_ros2  # noqa: F401 - the encoder's package
            from mcap.writer import Writer
        except ImportError:
            raise ConfigError("recording MCAP needs mcap and mcap-ros2-support "
                              "(pip install mcap mcap-ros2-support)") from None  # fmt: skip
        self.path = check_path(path)
        self.types = {t.name: t.type for t in topics} if topics else dict(_TYPES)
        self.counts: Counter[str] = Counter()
        self._file = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file)
        self._writer.start(profile="ros2", library=f"activeslam {_version()}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        if metadata:
            self._writer.add_metadata("activeslam", {str(k): str(v) for k, v in metadata.items()})

    def write(self, topic: str, message: dict, t: float, type_name: str | None = None) -> None:
        """Write ``message`` on ``topic`` logged at ``t`` seconds (its type from the
        topic table unless ``type_name`` is given)."""
        kind = type_name or self.types[topic]
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = self._writer.register_channel(
                topic, message_encoding="cdr", schema_id=self._schema(kind)
            )
        ns = int(round(t * 1e9))
        self._writer.add_message(channel, log_time=ns, data=encode(kind, message),
                                 publish_time=ns, sequence=self.counts[topic])  # fmt: skip
        self.counts[topic] += 1

    def _schema(self, kind: str) -> int:
        if kind not in self._schemas:
            self._schemas[kind] = self._writer.register_schema(
                kind, encoding="ros2msg", data=definition(kind).encode()
            )
        return self._schemas[kind]

    def write_all(self, batch: dict[str, dict], t: float) -> None:
        """Write each topic's message of ``batch`` (topic -> message) at ``t``."""
        for topic, message in batch.items():
            self.write(topic, message, t)

    def close(self) -> None:
        """Finish the file (its summary and index); idempotent."""
        if not self._file.closed:
            self._writer.finish()
            self._file.close()

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class ExploreRecorder:
    """The simulator's topics of an ``activeslam explore`` run, from its steps.

    ``add(n, obs, info, actions)`` after the reset (n = 0, no actions) and after each
    step (:func:`explore_recorder` does both), ``close()`` at the end. Per step: ``/scan`` (the LiDAR observation, a
    ``range_max`` reading as no return), ``/odom`` (odometry pose; twist = the action's
    command; covariance not tracked: zeros), ``/tf`` (map -> odom, odom ->
    base_footprint), ``/pose_covariance``; ``/tf_static`` once; ``/map`` every
    ``1 / (MAP_RATE dt)`` steps and at the end. No depth image (explore runs LiDAR-only).
    """

    def __init__(self, path: str | Path, env, world: str = "", seed: int | None = None,
                 source: str = "activeslam explore"):  # fmt: skip
        cfg = env.config
        self.sim = cfg.sim
        self.dt = float(cfg.sim.robot.dt)
        self.map_every = max(1, round(1.0 / (MAP_RATE * self.dt)))
        self.slam = env.slams[0]
        self.commands = np.asarray(THESIS_ACTIONS.commands, dtype=np.float64)  # the envs' actions
        self.depth = cfg.obs == "dict"  # a dict observation also carries the depth frame
        skip = set() if self.depth else {"/camera/depth/image_raw"}
        self.recorder = McapRecorder(path, [t for t in SIM_TOPICS if t.name not in skip],
                                     {"source": source, "world": world, "seed": seed,
                                      "dt": self.dt})  # fmt: skip
        self._last_step = -1
        self.seconds = 0.0
        """Wall time spent recording [s] (a run's ``wall_time_s`` includes it)."""

    def add(self, n: int, obs, info: dict, actions=None) -> None:
        """Record step ``n``'s messages (``obs`` the (1, B) LiDAR observation)."""
        start = time.perf_counter()
        t = n * self.dt
        if n == 0:
            self.recorder.write("/tf_static", messages.static_transforms(t, self.sim), t)
        if isinstance(obs, dict):  # obs="dict": (B, beams) LiDAR and (B, 1, H, W) depth
            self.recorder.write("/camera/depth/image_raw",
                                messages.depth_image(t, np.asarray(obs["depth"])[0, 0]), t)  # fmt: skip
            obs = np.asarray(obs["lidar"])[0]
        lidar = np.asarray(obs, dtype=np.float32).reshape(-1)
        lidar = np.where(lidar >= self.sim.lidar.range_max, np.float32(np.inf), lidar)
        velocity = np.zeros(2) if actions is None else self.commands[int(np.asarray(actions)[0])]
        odom = np.asarray(info["odometry"][0], dtype=np.float64)
        est = np.asarray(info["pose_estimate"][0], dtype=np.float64)
        cov = se2.body_to_world_cov(np.asarray(info["pose_covariance"][0]), est[2])
        mx, my, myaw = messages.map_to_odom(est, odom)
        f = messages.FRAMES
        batch = {
            "/scan": messages.laser_scan(t, lidar, self.sim.lidar, self.dt),
            "/odom": messages.odometry(t, odom, np.zeros((3, 3)), velocity),
            "/tf": messages.tf_message([
                messages.transform(t, f["map"], f["odom"], (mx, my, 0.0), myaw),
                messages.transform(t, f["odom"], f["base"], (odom[0], odom[1], 0.0), odom[2]),
            ]),
            "/pose_covariance": messages.pose_with_covariance(t, est, cov),
        }  # fmt: skip
        self.recorder.write_all(batch, t)
        if n % self.map_every == 0:
            self._write_map(n)
        self._last_step = n
        self.seconds += time.perf_counter() - start

    def _write_map(self, n: int) -> None:
        t = n * self.dt
        self.recorder.write("/map", messages.occupancy_grid(t, self.slam.occupancy_map()), t)

    def close(self) -> None:
        """The final map (if the last step had none) and the file's summary."""
        if self._last_step >= 0 and self._last_step % self.map_every != 0:
            self._write_map(self._last_step)
        self.recorder.close()


def explore_recorder(path: str | Path | None, rollout, world: str = "", seed: int | None = None,
                     source: str = "activeslam explore"):  # fmt: skip
    """Record ``rollout`` (``run_explore``'s one-robot :class:`~activeslam.rollout.Rollout`,
    just reset) to ``path``: step 0 now, then every ``rollout.step`` as it happens (the
    recorder wraps that method of this one object). Returns the :class:`ExploreRecorder`,
    to ``close()`` when the run ends, or None without a path (nothing recorded)."""
    if path is None:
        return None
    recorder = ExploreRecorder(path, rollout.env, world=world, seed=seed, source=source)
    recorder.add(0, rollout.obs, rollout.info)
    step = rollout.step

    def recorded_step(choice):
        out = step(choice)
        recorder.add(out.t + 1, out.next_obs, out.info, out.choice.actions)
        return out

    rollout.step = recorded_step
    return recorder


def read_mcap(path: str | Path, topics=None):
    """Yield ``(topic, message, log_time [s])`` of an MCAP file of ROS 2 messages, decoded
    from the schemas in the file (``mcap`` + ``mcap_ros2.decoder``; no ROS needed)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
            yield channel.topic, decoded, message.log_time * 1e-9
