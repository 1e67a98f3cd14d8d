"""The policies of a benchmark: baselines and learned policies of one or more networks.

``--policies`` is a comma-separated list of

- ``frontier``, ``random``, ``forward`` (:data:`~activeslam.policy.BASELINES`);
- a network: a checkpoint directory (with ``meta.json``) or ``builtin:NAME``, a
  directory under the package's ``models/`` (``builtin:det``, ``builtin:bayes``,
  ``builtin:zoo/det/seed0``); its name is the text as given;
- ``NAME=NET+NET+...``: one learned policy ``NAME`` of several networks (training
  seeds of one method), e.g. ``det=builtin:zoo/det/seed0+builtin:zoo/det/seed1``.

A learned policy acts greedily (``argmax mu``) on the depth frames of the camera it was
trained with (its ``meta.json`` ``config.env.sim.camera``); the robot, odometry, LiDAR
and SLAM are the benchmark's own, the same for every policy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from activeslam.errors import ConfigError
from activeslam.policy import BASELINES, make_baseline

__all__ = ["BenchPolicy", "checkpoint_dir", "make_policy", "network_camera", "parse_policies"]

MODELS = Path(__file__).resolve().parents[2] / "models"
"""The package's shipped networks (``builtin:NAME``)."""
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")


@dataclass(frozen=True)
class BenchPolicy:
    """A benchmarked policy: a baseline (no networks) or a learned one of ``networks``."""

    name: str
    networks: tuple[str, ...] = ()
    """Resolved checkpoint directories."""
    labels: tuple[str, ...] = ()
    """The networks as given (``builtin:det``, a path)."""

    @property
    def learned(self) -> bool:
        return bool(self.networks)

    @property
    def units(self) -> tuple[str, ...]:
        """What runs every episode: each network, or ``""`` for a baseline."""
        return self.labels or ("",)

    @property
    def slug(self) -> str:
        """The name as a file name."""
        return re.sub(r"[^A-Za-z0-9_.-]+", "_", self.name).strip("_") or "policy"


def parse_policies(text: str, where: str = "--policies") -> list[BenchPolicy]:
    """The policies of ``text`` (see the module docstring); distinct names, at least one."""
    out: list[BenchPolicy] = []
    for raw in str(text).split(","):
        raw = raw.strip()
        if not raw:
            raise ConfigError(f"{where} {text!r}: an empty item (two commas or a trailing comma)")
        policy = _parse_one(raw, where)
        if policy.name in {p.name for p in out} or policy.slug in {p.slug for p in out}:
            raise ConfigError(f"{where}: policy {policy.name!r} appears twice")
        out.append(policy)
    return out


def _parse_one(raw: str, where: str) -> BenchPolicy:
    if raw in BASELINES:
        return BenchPolicy(raw)
    name, sep, body = raw.partition("=")
    if not sep:
        name, body = raw.rstrip("/"), raw
    elif not _NAME.match(name):
        raise ConfigError(f"{where}: {raw!r}: NAME must be letters, digits, '_', '.' or '-'")
    labels = tuple(s.strip() for s in body.split("+"))
    if not sep and len(labels) > 1:
        raise ConfigError(f"{where}: {raw!r}: name a group of networks, NAME=NET+NET")
    if name in BASELINES:
        raise ConfigError(f"{where}: {raw!r}: the name {name!r} is a baseline's")
    return BenchPolicy(name, tuple(_resolve(s, raw, where) for s in labels), labels)


def _resolve(net: str, raw: str, where: str) -> str:
    """A network's checkpoint directory, or a one-line error naming the item."""
    if not net:
        raise ConfigError(f"{where}: {raw!r}: an empty network")
    return checkpoint_dir(net, where)


def checkpoint_dir(net: str, where: str) -> str:
    """The checkpoint directory of ``net`` (a directory or ``builtin:NAME``), resolved; a
    one-line error naming ``where`` and the baselines if it has no ``meta.json``."""
    path = MODELS / net.removeprefix("builtin:") if net.startswith("builtin:") else Path(net)
    if not (path / "meta.json").is_file():
        raise ConfigError(
            f"{where}: {net!r} is neither a baseline ({', '.join(BASELINES)}) nor a checkpoint "
            f"directory (no {path / 'meta.json'})"
        )
    return str(path.resolve())


def network_camera(checkpoint: str):
    """The depth camera a checkpoint was trained with (its ``config.env.sim.camera``)."""
    from activeslam.agents.checkpoint import read_meta
    from activeslam.config import from_dict
    from activeslam.sim import DepthCameraConfig

    env = read_meta(checkpoint).get("config", {}).get("env") or {}
    camera = (env.get("sim") or {}).get("camera") or {}
    return from_dict(DepthCameraConfig, camera, where=f"{checkpoint}/meta.json:config.env")


def make_policy(policy: BenchPolicy, unit: int):
    """The :class:`~activeslam.policy.Policy` of ``policy``'s network ``unit`` (greedy)."""
    if not policy.learned:
        return make_baseline(policy.name)
    from activeslam.agents import ActorPolicy, load_actor

    actor = load_actor(policy.networks[unit])
    return ActorPolicy(actor, "greedy", variance=False, signals=())
