"""Gazebo SDF import: the static collision geometry of a ``.world`` or ``.sdf`` file.

What is read: ``<model>`` (nested too), ``<link>``, ``<collision>`` and their
``<pose>``s, composed in the plane (x, y, yaw; z kept for heights); ``<include>``
of ``model://NAME[/SUB]`` through a model search path, the include's ``<pose>``
replacing the model's own pose (SDF semantics); ``<box>``, ``<cylinder>`` and
``<sphere>`` geometry. Obstacles are assumed to stand on the floor: a shape's
height is the z of its top. Skipped: ``<plane>`` (the ground) silently,
``<mesh>`` and other geometry with a warning, remote (``http``) includes with a
warning. Roll and pitch are ignored (warned when not ~0).
"""

from __future__ import annotations

import math
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from activeslam.errors import WorldError
from activeslam.world.grid import World
from activeslam.world.shapes import Box, Cylinder, Shape, rasterize

__all__ = ["SDFImport", "read_sdf_shapes", "world_from_sdf"]


@dataclass(frozen=True)
class _Pose:
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0

    def compose(self, other: _Pose) -> _Pose:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return _Pose(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.z + other.z,
            self.yaw + other.yaw,
        )


@dataclass
class SDFImport:
    """Result of an SDF import: shapes plus what was skipped and why."""

    shapes: list[Shape]
    skipped: list[str]


def _parse_pose(elem: ET.Element | None, where: str) -> _Pose:
    if elem is None or elem.text is None or not elem.text.strip():
        return _Pose()
    try:
        vals = [float(v) for v in elem.text.split()]
    except ValueError:
        raise WorldError(f"{where}: <pose> must hold 6 numbers, got {elem.text!r}") from None
    if len(vals) != 6:
        raise WorldError(f"{where}: <pose> must hold 6 numbers, got {elem.text!r}")
    x, y, z, roll, pitch, yaw = vals
    if abs(roll) > 1e-3 or abs(pitch) > 1e-3:
        warnings.warn(f"{where}: roll/pitch ignored in pose {elem.text.strip()!r}", stacklevel=4)
    return _Pose(x, y, z, yaw)


def _floats(elem: ET.Element | None, n: int, where: str) -> list[float]:
    if elem is None or elem.text is None:
        raise WorldError(f"{where}: missing value")
    try:
        vals = [float(v) for v in elem.text.split()]
    except ValueError:
        raise WorldError(f"{where}: expected {n} numbers, got {elem.text!r}") from None
    if len(vals) != n:
        raise WorldError(f"{where}: expected {n} numbers, got {elem.text!r}")
    return vals


class _Importer:
    def __init__(self, model_path: Sequence[Path]):
        self.model_path = list(model_path)
        self.shapes: list[Shape] = []
        self.skipped: list[str] = []
        self._depth = 0

    def skip(self, msg: str) -> None:
        self.skipped.append(msg)
        warnings.warn(msg, stacklevel=3)

    # -- structure ----------------------------------------------------------------
    def container(self, elem: ET.Element, frame: _Pose, where: str) -> None:
        """Walk a <world> or <model>'s children in ``frame``."""
        for child in elem:
            if child.tag == "model":
                self.model(child, frame, f"{where}/model[{child.get('name', '?')}]")
            elif child.tag == "include":
                self.include(child, frame, where)
            elif child.tag == "link":
                self.link(child, frame, f"{where}/link[{child.get('name', '?')}]")

    def model(self, elem: ET.Element, parent: _Pose, where: str, pose: _Pose | None = None) -> None:
        own = pose if pose is not None else _parse_pose(elem.find("pose"), where)
        self.container(elem, parent.compose(own), where)

    def link(self, elem: ET.Element, model: _Pose, where: str) -> None:
        frame = model.compose(_parse_pose(elem.find("pose"), where))
        for col in elem.findall("collision"):
            cwhere = f"{where}/collision[{col.get('name', '?')}]"
            self.collision(col, frame.compose(_parse_pose(col.find("pose"), cwhere)), cwhere)

    def collision(self, elem: ET.Element, pose: _Pose, where: str) -> None:
        geom = elem.find("geometry")
        if geom is None or len(geom) == 0:
            self.skip(f"{where}: no <geometry>, skipped")
            return
        g = geom[0]
        if g.tag == "box":
            sx, sy, sz = _floats(g.find("size"), 3, f"{where}/box/size")
            top = pose.z + 0.5 * sz
            if top > 1e-3:
                self.shapes.append(Box(pose.x, pose.y, pose.yaw, sx, sy, top))
        elif g.tag == "cylinder":
            (r,) = _floats(g.find("radius"), 1, f"{where}/cylinder/radius")
            (length,) = _floats(g.find("length"), 1, f"{where}/cylinder/length")
            top = pose.z + 0.5 * length
            if top > 1e-3:
                self.shapes.append(Cylinder(pose.x, pose.y, r, top))
        elif g.tag == "sphere":
            (r,) = _floats(g.find("radius"), 1, f"{where}/sphere/radius")
            if pose.z + r > 1e-3:
                self.shapes.append(Cylinder(pose.x, pose.y, r, pose.z + r))
        elif g.tag == "plane":
            return
        else:
            self.skip(f"{where}: <{g.tag}> geometry not supported, skipped")

    def include(self, elem: ET.Element, parent: _Pose, where: str) -> None:
        uri = (elem.findtext("uri") or "").strip()
        iwhere = f"{where}/include[{uri}]"
        if not uri.startswith("model://"):
            self.skip(f"{iwhere}: only model:// URIs can be resolved offline, skipped")
            return
        model_dir = self.resolve(uri[len("model://") :])
        if model_dir is None:
            self.skip(
                f"{iwhere}: model not found in search path {[str(p) for p in self.model_path]}"
            )
            return
        sdf_file = _model_sdf_file(model_dir)
        if self._depth > 16:
            raise WorldError(f"{iwhere}: includes nested too deeply (a cycle?)")
        root = _parse_xml(sdf_file)
        models = (
            root.findall("model") if root.tag == "sdf" else [root] if root.tag == "model" else []
        )
        if not models:
            raise WorldError(f"{sdf_file}: no <model> element")
        pose_elem = elem.find("pose")
        self._depth += 1
        for m in models:
            pose = _parse_pose(pose_elem, iwhere) if pose_elem is not None else None
            self.model(m, parent, f"{sdf_file}:model[{m.get('name', '?')}]", pose)
        self._depth -= 1

    def resolve(self, name: str) -> Path | None:
        for base in self.model_path:
            cand = base / name
            if cand.is_dir() and (
                (cand / "model.config").exists() or (cand / "model.sdf").exists()
            ):
                return cand
        return None


def _model_sdf_file(model_dir: Path) -> Path:
    config = model_dir / "model.config"
    if config.exists():
        root = _parse_xml(config)
        names = [e.text.strip() for e in root.iter("sdf") if e.text and e.text.strip()]
        for name in names:
            if (model_dir / name).exists():
                return model_dir / name
    if (model_dir / "model.sdf").exists():
        return model_dir / "model.sdf"
    raise WorldError(f"{model_dir}: no model.sdf (nor an <sdf> file named in model.config)")


def _parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except FileNotFoundError:
        raise WorldError(f"{path}: file not found") from None
    except OSError as exc:
        raise WorldError(f"{path}: cannot read ({exc.strerror})") from None
    except ET.ParseError as exc:
        raise WorldError(f"{path}: malformed XML ({exc})") from None


def _default_model_path(path: Path) -> list[Path]:
    paths = [path.parent, path.parent.parent / "models", path.parent / "models"]
    env = os.environ.get("GAZEBO_MODEL_PATH", "")
    paths += [Path(p) for p in env.split(os.pathsep) if p]
    return paths


def read_sdf_shapes(path: str | Path, model_path: Sequence[str | Path] | None = None) -> SDFImport:
    """Collect the static collision shapes of an SDF world or model file.

    Args:
        path: a ``.world`` or ``.sdf`` file.
        model_path: directories searched for ``model://`` includes; default: the
            file's directory, ``../models`` beside it, and ``$GAZEBO_MODEL_PATH``.
    """
    path = Path(path)
    root = _parse_xml(path)
    search = [Path(p) for p in model_path] if model_path is not None else _default_model_path(path)
    imp = _Importer(search)
    where = str(path)
    if root.tag == "sdf":
        worlds = root.findall("world")
        if worlds:
            for w in worlds:
                imp.container(w, _Pose(), f"{where}:world")
        else:
            imp.container(root, _Pose(), where)
    elif root.tag in ("world", "model"):
        imp.container(root, _Pose(), where) if root.tag == "world" else imp.model(
            root, _Pose(), where
        )
    else:
        raise WorldError(f"{path}: root element <{root.tag}> is not <sdf>, <world> or <model>")
    return SDFImport(imp.shapes, imp.skipped)


def world_from_sdf(
    path: str | Path,
    *,
    resolution: float = 0.05,
    model_path: Sequence[str | Path] | None = None,
    spawns=None,
) -> World:
    """Rasterise an SDF world into a :class:`World`.

    Without ``spawns`` the spawn is the origin (Gazebo's default robot pose) when
    it is free, else the free cell farthest from obstacles.
    """
    result = read_sdf_shapes(path, model_path)
    if not result.shapes:
        raise WorldError(
            f"{path}: no box/cylinder/sphere collision geometry found "
            f"({len(result.skipped)} element(s) skipped)"
        )
    world = rasterize(result.shapes, resolution=resolution, name=str(path))
    if spawns is None:
        if world.is_free(0.0, 0.0) and _clear_at(world, 0.0, 0.0) >= 0.2:
            spawns = [(0.0, 0.0, 0.0)]
        else:
            import numpy as np

            inner = _enclosed(world)
            edt = np.where(inner, world.clearance(), -1.0)
            iy, ix = np.unravel_index(int(np.argmax(edt)), edt.shape)
            x, y = world.grid_to_world(ix + 0.5, iy + 0.5)
            spawns = [(float(x), float(y), 0.0)]
    return world.with_spawns(spawns)


def _clear_at(world: World, x: float, y: float) -> float:
    gx, gy = world.world_to_grid(x, y)
    return float(world.clearance()[int(gy), int(gx)])


def _enclosed(world: World):
    """Free cells not connected to the map border (inside the building), or all free cells."""
    import numpy as np
    from scipy.ndimage import label

    labels, n = label(~world.occupied)
    border = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])))
    inner = (labels > 0) & ~np.isin(labels, list(border))
    return inner if inner.any() else ~world.occupied
