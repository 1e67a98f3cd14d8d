"""Records <-> JSON: typed reading with one-line errors, atomic writing.

JSON has no NaN or infinity: a non-finite float is written as ``null`` and a
``null`` read into a ``float`` field is NaN again (a ``float | None`` field keeps
``None``). Field metadata ``{"json": NAME}`` renames a field in JSON; ``{"omit_none":
True}`` leaves it out while it is None (an optional block that older files lack).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from activeslam.errors import ResultError
from activeslam.results.records import SCHEMA_VERSION

__all__ = ["from_json", "json_name", "read_result", "to_json", "write_result"]

T = TypeVar("T")


def json_name(f: dataclasses.Field) -> str:
    """A field's key in JSON."""
    return f.metadata.get("json", f.name)


def to_json(value: Any) -> Any:
    """A record (recursively) as plain JSON values; non-finite floats become None."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {json_name(f): to_json(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not (f.metadata.get("omit_none") and getattr(value, f.name) is None)}  # fmt: skip
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def from_json(cls: type[T], data: Any, where: str = "") -> T:
    """Read record ``cls`` from JSON ``data``; a missing, unknown or ill-typed field is a
    :class:`ResultError` naming ``where`` and the field."""
    if not isinstance(data, dict):
        raise ResultError(f"{where}: expected an object for {cls.__name__}, got {_kind(data)}")
    hints = typing.get_type_hints(cls)
    fields = {json_name(f): f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ResultError(f"{where}: unknown field(s) {unknown} for {cls.__name__}")
    kwargs = {}
    for key, f in fields.items():
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ResultError(f"{where}: missing field {key!r} of {cls.__name__}")
            continue
        kwargs[f.name] = _read(hints[f.name], data[key], f"{where}.{key}" if where else key)
    return cls(**kwargs)


def _read(tp: Any, value: Any, where: str) -> Any:
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        (inner,) = [a for a in args if a is not type(None)]
        return _read(inner, value, where)
    if dataclasses.is_dataclass(tp):
        return from_json(tp, value, where)
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise ResultError(f"{where}: expected a list, got {_kind(value)}")
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ResultError(f"{where}: expected {len(args)} items, got {len(value)}")
            return tuple(
                _read(a, v, f"{where}[{i}]")
                for i, (a, v) in enumerate(zip(args, value, strict=True))
            )
        inner = args[0] if args else Any
        items = [_read(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict):
            raise ResultError(f"{where}: expected an object, got {_kind(value)}")
        inner = args[1] if args else Any
        return {k: _read(inner, v, f"{where}.{k}") for k, v in value.items()}
    return _scalar(tp, value, where)


def _scalar(tp: Any, value: Any, where: str) -> Any:
    if tp is float:
        if value is None:
            return math.nan
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    elif tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif tp is bool or tp is str:
        if isinstance(value, tp):
            return value
    else:
        raise TypeError(f"unsupported field type {tp!r}")
    raise ResultError(f"{where}: expected {tp.__name__}, got {_kind(value)}")


def _kind(value: Any) -> str:
    return "null" if value is None else f"{type(value).__name__} {value!r}"[:80]


def write_result(path: str | Path, record: Any) -> Path:
    """Write ``record`` as JSON to ``path`` (atomically: a temporary file, then a rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(to_json(record), indent=2))
    os.replace(tmp, path)
    return path


def read_result(path: str | Path, cls: type[T]) -> T:
    """Read a ``metrics.json`` of record ``cls``, checking its kind and schema version."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise ResultError(f"{path}: cannot read ({exc.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ResultError(f"{path}: expected a JSON object, got {type(data).__name__}")
    kind = getattr(cls, "KIND", None)
    if kind is not None and data.get("kind") != kind:
        raise ResultError(f"{path}: kind {data.get('kind')!r}, expected {kind!r}")
    version = data.get("schema_version")
    if version is None:
        raise ResultError(
            f"{path}: written by an older activeslam (no schema_version); "
            f"run the job again to write schema version {SCHEMA_VERSION}"
        )
    if version != SCHEMA_VERSION:
        raise ResultError(
            f"{path}: schema_version {version!r}; this activeslam reads version {SCHEMA_VERSION}"
        )
    return from_json(cls, data, str(path))
