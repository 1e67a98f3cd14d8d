"""``tf2_msgs/msg/TFMessage`` for rclpy where no ``tf2_msgs`` package is installed.

The ROS 2 wheels on the package index (``ros-rclpy``, ``ros-geometry-msgs``, ...) have no
``tf2_msgs``, and ``/tf`` needs its ``TFMessage``. A ROS installation (``/opt/ros/...``)
has it and :func:`ensure_tf2_msgs` simply imports it. Otherwise it builds the one message
the way ``colcon build`` would, from its interface definition
(``geometry_msgs/TransformStamped[] transforms``), with the installed rosidl generators
(C, Python, and the C, Fast DDS and introspection type supports) and the C/C++ compiler,
into a cache directory keyed by the interpreter and the rclpy version
(``$ACTIVESLAM_ROS_CACHE``, default ``~/.cache/activeslam/ros``), about 5 s once. The
result is the same DDS type (``tf2_msgs::msg::dds_::TFMessage_``, same type hash) as
the official package, so rviz2 and tf2 listeners read it.

The generated libraries are loaded with ``RTLD_GLOBAL`` before rclpy asks for them by
name, so no ``LD_LIBRARY_PATH`` change is needed.
"""

from __future__ import annotations

import ctypes
import fcntl
import hashlib
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from activeslam.errors import ActiveSLAMError

__all__ = ["Tf2BuildError", "cache_dir", "ensure_tf2_msgs"]

IDL = """\
#include "geometry_msgs/msg/TransformStamped.idl"

module tf2_msgs {
  module msg {
    struct TFMessage {
      sequence<geometry_msgs::msg::TransformStamped> transforms;
    };
  };
};
"""
LIBS = ("rosidl_generator_c", "rosidl_typesupport_fastrtps_c",
        "rosidl_typesupport_introspection_c", "rosidl_typesupport_c", "rosidl_generator_py")  # fmt: skip
"""The package's libraries, in load order (each needs the ones before it)."""


class Tf2BuildError(ActiveSLAMError):
    """tf2_msgs is not installed and could not be built here."""


def cache_dir() -> Path:
    """Where the built package lives: one folder per interpreter and rclpy version."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        rclpy_version = version("ros-rclpy")
    except PackageNotFoundError:
        rclpy_version = "unknown"
    key = hashlib.sha256(f"{sys.prefix}|{sys.version}|{rclpy_version}|{IDL}".encode())
    root = Path(os.environ.get("ACTIVESLAM_ROS_CACHE") or Path.home() / ".cache/activeslam/ros")
    return root / f"tf2_msgs-{key.hexdigest()[:16]}"


def ensure_tf2_msgs():
    """The ``tf2_msgs.msg`` module: the installed one, or the cached build (made if
    missing). Raises :class:`Tf2BuildError` (one line) when it cannot be built."""
    try:
        import tf2_msgs.msg

        return tf2_msgs.msg
    except ImportError:
        pass
    where = cache_dir()
    where.mkdir(parents=True, exist_ok=True)
    with open(where / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (where / "done").exists():
            _build(where)
            (where / "done").write_text("ok\n")
    for lib in LIBS:
        ctypes.CDLL(str(where / "lib" / f"libtf2_msgs__{lib}.so"), mode=ctypes.RTLD_GLOBAL)
    sys.path.insert(0, str(where / "python"))
    import tf2_msgs.msg

    return tf2_msgs.msg


def _build(where: Path) -> None:
    for part in ("gen", "include", "lib", "python"):
        shutil.rmtree(where / part, ignore_errors=True)
    _generate(where)
    gen, inc = where / "gen", where / "include" / "tf2_msgs"
    for ts in ("c", "fastrtps_c", "introspection_c"):
        shutil.copytree(gen / ts / "msg", inc / "msg", dirs_exist_ok=True)
    pkg = where / "python" / "tf2_msgs"
    shutil.copytree(gen / "py" / "msg", pkg / "msg")
    (pkg / "__init__.py").write_text("")
    (where / "lib").mkdir()
    for cmd in _compile_commands(where):
        out = subprocess.run(cmd, capture_output=True, text=True)
        if out.returncode != 0:
            first = (out.stderr.strip().splitlines() or ["?"])[0]
            raise Tf2BuildError(f"tf2_msgs is not installed and building it failed: {first}")


def _generate(where: Path) -> None:
    """The rosidl generators' sources under ``where/gen/<generator>``."""
    try:
        import rosidl_cli.extensions as extensions
        from rosidl_cli.command.generate import api
    except ImportError as exc:
        raise Tf2BuildError(
            f"tf2_msgs is not installed and {exc.name} is missing to build it"
        ) from None
    idl = where / "src" / "tf2_msgs" / "msg" / "TFMessage.idl"
    idl.parent.mkdir(parents=True, exist_ok=True)
    idl.write_text(IDL)
    load = extensions.load_entry_points
    env = os.environ.get("AMENT_PREFIX_PATH")
    # The wheels register each generator twice (dist-info and egg-info): not strict.
    extensions.load_entry_points = lambda group, *, specs=None, strict=False: load(
        group, specs=specs, strict=False
    )
    os.environ["AMENT_PREFIX_PATH"] = env or sys.prefix
    quiet = logging.getLogger("rosidl_cli")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        api.generate(package_name="tf2_msgs", interface_files=[f"{idl.parents[1]}:msg/TFMessage.idl"],
                     include_paths=[str(Path(sys.prefix) / "share")], output_path=where / "gen",
                     types=["c", "py"], typesupports=["c", "fastrtps_c", "introspection_c"])  # fmt: skip
    except Exception as exc:  # noqa: BLE001 - the generators raise anything
        raise Tf2BuildError(f"tf2_msgs is not installed and generating it failed: {exc}") from None
    finally:
        extensions.load_entry_points = load
        quiet.setLevel(level)
        if env is None:
            os.environ.pop("AMENT_PREFIX_PATH", None)


def _compile_commands(where: Path) -> list[list[str]]:
    import numpy

    prefix, gen, lib = Path(sys.prefix), where / "gen", where / "lib"
    inc = [f"-I{where / 'include'}", f"-I{prefix / 'include'}",
           *(f"-I{d}" for d in sorted((prefix / "include").glob("*/")) if d.is_dir()),
           f"-I{sysconfig.get_paths()['include']}", f"-I{numpy.get_include()}"]  # fmt: skip
    link = [f"-L{lib}", f"-L{prefix / 'lib'}", f"-Wl,-rpath,{lib}", f"-Wl,-rpath,{prefix / 'lib'}"]
    base = ["-shared", "-fPIC", "-O2", "-w", *inc]
    det = gen / "c" / "msg" / "detail"

    def so(name: str, sources, libs, cxx=False, out: Path | None = None) -> list[str]:
        out = out or lib / f"libtf2_msgs__{name}.so"
        tool = ["g++", "-std=c++17"] if cxx else ["gcc"]
        return [*tool, *base, *map(str, sources), "-o", str(out), f"-Wl,-soname,{out.name}", *link,
                *(f"-l{x}" for x in libs)]  # fmt: skip

    gc = "tf2_msgs__rosidl_generator_c"
    cmds = [
        so("rosidl_generator_c", [det / "tf_message__functions.c", det / "tf_message__description.c",
           det / "tf_message__type_support.c"], ["geometry_msgs__rosidl_generator_c",
           "rosidl_runtime_c", "rcutils"]),
        so("rosidl_typesupport_fastrtps_c", [gen / "fastrtps_c/msg/detail/tf_message__type_support_c.cpp"],
           [gc, "geometry_msgs__rosidl_typesupport_fastrtps_c", "rosidl_typesupport_fastrtps_c",
            "fastcdr", "rmw", "rosidl_runtime_c", "rcutils"], cxx=True),
        so("rosidl_typesupport_introspection_c", [gen / "introspection_c/msg/detail/tf_message__type_support.c"],
           [gc, "geometry_msgs__rosidl_typesupport_introspection_c",
            "rosidl_typesupport_introspection_c", "rosidl_runtime_c"]),
        so("rosidl_typesupport_c", [gen / "c/msg/tf_message__type_support.cpp"],
           [gc, "rosidl_typesupport_c", "rosidl_runtime_c", "rcutils"], cxx=True),
        so("rosidl_generator_py", [gen / "py/msg/_tf_message_s.c"],
           [gc, "geometry_msgs__rosidl_generator_py", "geometry_msgs__rosidl_generator_c",
            "rosidl_runtime_c", "rcutils"]),
    ]  # fmt: skip
    pkg = where / "python" / "tf2_msgs"
    for ts in ("c", "fastrtps_c", "introspection_c"):
        cmds.append(so("", [gen / f"py/_tf2_msgs_s.ep.rosidl_typesupport_{ts}.c"],
                       ["tf2_msgs__rosidl_generator_py", f"tf2_msgs__rosidl_typesupport_{ts}", gc,
                        "rosidl_runtime_c"], out=pkg / f"tf2_msgs_s__rosidl_typesupport_{ts}.so"))  # fmt: skip
    return cmds
